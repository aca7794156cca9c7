#!/usr/bin/python3
"""Plot a run from its `torquelab export`: joint angles, applied torques and the F/T force over
HAL time, with the active controller's phases shaded.

<<<<<<< HEAD
  build/bin/torquelab export runs/demo-STAMP.lcmlog --format hdf5 --out exports
=======
  torquelab export runs/demo-STAMP.lcmlog --format hdf5 --out exports
>>>>>>> docs
  /usr/bin/python3 docs/examples/plot_run.py exports/demo-STAMP.h5 [--out run.png]

Reads the HDF5 file with h5py into pandas DataFrames, one per channel (python3-h5py,
python3-pandas, python3-matplotlib from Debian; scripts/setup installs them). A CSV export
(`--format csv`, a folder) works too: pass the folder.
"""
import argparse
import json
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def load(path):
    """{channel: DataFrame} and the run's metadata, from an .h5 file or a CSV export folder."""
    if os.path.isdir(path):
        with open(os.path.join(path, "metadata.json")) as f:
            meta = json.load(f)
        tables = {ch: pd.read_csv(os.path.join(path, ch + ".csv"), keep_default_na=False, na_values={"t": [""]})
                  for ch, info in meta["channels"].items() if info["rows"] > 0}
        return tables, meta
    tables = {}
    with h5py.File(path, "r") as f:
        meta = json.loads(f.attrs["metadata_json"])
        for ch, g in f.items():
            if g.attrs["rows"] == 0:
                continue
            cols = {}
            for c in g.attrs["columns"]:
                d = g[c]
                cols[c] = d.asstr()[()] if h5py.check_string_dtype(d.dtype) else d[()]
            tables[ch] = pd.DataFrame(cols)
    return tables, meta


def phases(sup):
    """(start, end, controller) spans from the supervisor's status: the controller being blended
    in counts from the start of its blend."""
    sup = sup.dropna(subset=["t"])
    name = sup["blending_to"].where(sup["blending_to"] != "", sup["active"])
    name = name.where(sup["commanding"] == 1, "(not commanding)")
    spans, start, cur = [], None, None
    for t, n in zip(sup["t"], name):
        if n != cur:
            if cur is not None:
                spans.append((start, t, cur))
            start, cur = t, n
    if cur is not None:
        spans.append((start, sup["t"].iloc[-1], cur))
    return spans


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("export", help="RUN.h5, or the folder of a CSV export")
    ap.add_argument("--out", default="run.png")
    ap.add_argument("--prefix", default="ARM")
    a = ap.parse_args()
    tables, meta = load(a.export)
    js = tables[a.prefix + "_JOINT_STATE"]
    n = meta["num_joints"]
    rows = 3 if a.prefix + "_FT" in tables else 2
    fig, axes = plt.subplots(rows, 1, sharex=True, figsize=(11, 2.6 * rows + 1))

    for i in range(1, n + 1):
        axes[0].plot(js["t"], js[f"q{i}"], label=f"q{i}", lw=1)
        axes[1].plot(js["t"], js[f"tau_applied{i}"], label=f"τ{i}", lw=0.8)
    axes[0].set_ylabel("joint angle (rad)")
    axes[1].set_ylabel("applied torque (N·m)")
    axes[0].legend(ncol=n, fontsize=7, loc="upper right")
    axes[1].legend(ncol=n, fontsize=7, loc="upper right")
    if rows == 3:
        ft = tables[a.prefix + "_FT"]
        for c in ("fx", "fy", "fz"):
            axes[2].plot(ft["t"], ft[c], label=c, lw=0.8)
        axes[2].set_ylabel(f"F/T force (N, {meta.get('ft_frame', 'sensor')} frame)")
        axes[2].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("HAL time (s)")

    sup = tables.get(a.prefix + "_SUPERVISOR_STATUS")
    if sup is not None:
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        seen = {}
        for t0, t1, name in phases(sup):
            c = seen.setdefault(name, colours[len(seen) % len(colours)])
            for ax in axes:
                ax.axvspan(t0, t1, color=c, alpha=0.08, lw=0)
            if t1 - t0 < 0.3:  # a span of a few statuses (enable, disable): shaded, not labelled
                continue
            axes[0].text(t0, 1.01, name, transform=axes[0].get_xaxis_transform(), fontsize=7, rotation=20,
                         va="bottom")
    title = f"{meta.get('experiment', 'run')}: {meta.get('robot')} on {meta.get('backend')}"
    if not str(meta.get("git_describe", "")).startswith("not recorded"):
        title += f" (torquelab {meta['git_describe']})"
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}: {len(js)} joint states over {js['t'].iloc[-1] - js['t'].iloc[0]:.1f} s")


if __name__ == "__main__":
    main()
