#!/usr/bin/env python3
"""Plot bench_smoothness's CSV: per run, p99 of the largest joint's |Δτ| per cycle and the share of
cycles above 0.5 N·m, against issue 21's targets (0.2 N·m, 1 %). Writes NAME.png beside NAME.csv.

usage: plot_smoothness.py FILE.csv
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {("sim", "lockstep"): "#4c72b0", ("can", "lockstep"): "#55a868",
           ("sim", "realtime"): "#8172b2", ("can", "realtime"): "#c44e52"}


def main():
    if len(sys.argv) != 2 or not sys.argv[1].endswith(".csv"):
        sys.exit("usage: plot_smoothness.py FILE.csv (bench_smoothness --csv FILE.csv)")
    with open(sys.argv[1]) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{sys.argv[1]}: no runs")
    labels = [f"{r['robot']} {r['plugin']}" for r in rows]
    combos = sorted(set(labels), key=labels.index)
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    width = 0.8 / len(COLOURS)
    for k, (key, colour) in enumerate(COLOURS.items()):
        xs, p99, above = [], [], []
        for r, label in zip(rows, labels):
            if (r["path"], r["timing"]) != key:
                continue
            xs.append(combos.index(label) - 0.4 + (k + 0.5) * width)
            p99.append(float(r["p99_dtau_Nm"]))
            above.append(100 * float(r["above_0_5_share"]))
        if xs:
            axes[0].bar(xs, p99, width, color=colour, label=f"{key[0]}, {key[1]}")
            axes[1].bar(xs, above, width, color=colour)
    axes[0].axhline(0.2, color="k", linestyle="--", linewidth=1, label="target")
    axes[1].axhline(1.0, color="k", linestyle="--", linewidth=1)
    axes[0].set_ylabel("p99 |Δτ| per cycle (N·m)")
    axes[1].set_ylabel("cycles above 0.5 N·m (%)")
    axes[0].legend(fontsize=8, ncol=5)
    axes[1].set_xticks(range(len(combos)))
    axes[1].set_xticklabels(combos, rotation=30, ha="right", fontsize=8)
    axes[0].set_title("Torque smoothness on the realistic plant, every plugin on every robot (bench_smoothness)")
    fig.tight_layout()
    out = os.path.splitext(sys.argv[1])[0] + ".png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
