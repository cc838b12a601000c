#!/usr/bin/env python3
"""The raceway's depth against the gas cell's size, from grid studies run by `raceway sweep`
(a `gas.cells` axis over a box 0.15 m long, as the quick slot's): one line per study, read from
each case's analysis.json (raceway's own depth, in its own cells), and optionally one per study
read from the particles on a fixed measuring grid (tools/particle-depth.py).

usage: tools/grid-convergence.py OUT.png LABEL=STUDY_DIR[@COL=VALUE]...
       [--particles LABEL=STUDY_DIR[@COL=VALUE]:T0:T1]...
       [--length 0.15] [--diameter 0.006]
Needs numpy and matplotlib.
"""

import argparse
import csv
import importlib.util
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).parent
spec = importlib.util.spec_from_file_location("particle_depth", HERE / "particle-depth.py")
particle_depth = importlib.util.module_from_spec(spec)
spec.loader.exec_module(particle_depth)


def cases(study, length):
    """(cell size in mm, case dir) of a study's completed cases, coarsest first. STUDY_DIR@COL=VALUE
    keeps the cases whose sweep.csv column COL reads VALUE."""
    study, _, keep = study.partition("@")
    col, _, value = keep.partition("=")
    rows = csv.DictReader(open(Path(study) / "sweep.csv"))
    out = []
    for row in rows:
        if row["status"] == "completed" and (not col or row[col] == value):
            nx = int(row["gas.cells"].strip("[]").split(";")[0])
            out.append((1e3 * length / nx, Path(study) / "cases" / row["case"]))
    return sorted(out, reverse=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out")
    ap.add_argument("studies", nargs="+", help="LABEL=STUDY_DIR")
    ap.add_argument("--particles", action="append", default=[], help="LABEL=STUDY_DIR:T0:T1")
    ap.add_argument("--length", type=float, default=0.15)
    ap.add_argument("--diameter", type=float, default=0.006)
    a = ap.parse_args()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for spec_ in a.studies:
        label, study = spec_.split("=", 1)
        pts = [(h, json.load(open(d / "analysis.json"))["raceway"]) for h, d in cases(study, a.length)]
        h = [p[0] for p in pts]
        ax.errorbar(h, [1e3 * r["depth_mean"] for _, r in pts], [1e3 * r["depth_std"] for _, r in pts],
                    marker="o", capsize=3, label=label)
    pd_args = argparse.Namespace(z=0.055, width=0.005, half=0.01, theta=0.6, depth_y=0.02, length=a.length)
    for spec_ in a.particles:
        label, rest = spec_.split("=", 1)
        study, t0, t1 = rest.rsplit(":", 2)
        h, mean, std = [], [], []
        for size, d in cases(study, a.length):
            got = particle_depth.depths(d, float(t0), float(t1), pd_args)
            h.append(size)
            mean.append(np.mean(got))
            std.append(np.std(got, ddof=1))
        ax.errorbar(h, mean, std, marker="s", linestyle="--", capsize=3, label=label)
    ax.axvline(1.5e3 * a.diameter, color="grey", linewidth=0.8, linestyle=":")
    ax.text(1.5e3 * a.diameter, ax.get_ylim()[0], " cells of 1.5 particle diameters", color="grey",
            fontsize=8, va="bottom")
    ax.invert_xaxis()
    ax.set_xlabel("gas cell size, mm (finer to the right)")
    ax.set_ylabel("raceway depth, mm")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(a.out)


if __name__ == "__main__":
    main()
