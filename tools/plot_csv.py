#!/usr/bin/env python3
"""Plot a CSV whose first column is x and the others are series: writes NAME.png beside NAME.csv.

usage: plot_csv.py FILE.csv [--title T] [--ylabel Y]
"""
import argparse
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("--title", default="")
    ap.add_argument("--ylabel", default="")
    a = ap.parse_args()
    with open(a.csv) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(v) for v in r] for r in rows[1:]]
    cols = list(zip(*data))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i in range(1, len(header)):
        ax.plot(cols[0], cols[i], label=header[i], linestyle="--" if "closed" in header[i] or "goal" in header[i] else "-")
    ax.set_xlabel(header[0])
    ax.set_ylabel(a.ylabel)
    ax.set_title(a.title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = os.path.splitext(a.csv)[0] + ".png"
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
