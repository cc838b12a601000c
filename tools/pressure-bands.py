#!/usr/bin/env python3
"""Where the variance of a run's pressure lies in frequency: below the analysis cutoff (the
long-term part), between it and F Hz, and above F Hz, over the window and at the cutoff that
`raceway analyze` used (read from RUN/analysis.json). With --comb F0, also the share within
1.5 Hz of F0 and its first four harmonics: a furnace scenario that consumes one particle every
1/F0 seconds puts a line there.

The split is a plain periodogram of the pressure less its least-squares line over the window,
so its share below the cutoff differs slightly from `raceway analyze`'s, which mirrors the
signal before it filters; both are printed.

usage: tools/pressure-bands.py RUN... [--above 20] [--comb 50]
Needs numpy. Reads RUN/series.csv (the first `pressure_*` column, or --column) and
RUN/analysis.json.
"""

import argparse
import csv
import json
from pathlib import Path

import numpy as np


def bands(run, above, comb, column):
    a = json.loads((run / "analysis.json").read_text())
    t0, t1 = a["window"]
    cutoff = a["cutoff"]
    with open(run / "series.csv") as f:
        rows = list(csv.DictReader(f))
    col = column or next(c for c in rows[0] if c.startswith("pressure_"))
    t = np.array([float(r["time"]) for r in rows])
    p = np.array([float(r[col]) for r in rows])
    keep = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    t, p = t[keep], p[keep]
    x = p - np.polyval(np.polyfit(t, p, 1), t)
    f = np.fft.rfftfreq(len(x), np.median(np.diff(t)))
    power = np.abs(np.fft.rfft(x)) ** 2
    power[0] = 0.0
    total = power.sum()
    low = power[f < cutoff].sum() / total
    high = power[f > above].sum() / total
    out = {
        "run": str(run),
        "column": col,
        "window": f"{t0:.2f}-{t1:.2f} s",
        "cutoff_hz": round(cutoff, 3),
        "analyze_share": round(a["pressure"]["long_term_share"], 3),
        "amplitude": round(a["pressure"]["long_term_std"] / abs(a["pressure"]["mean"]), 4),
        "below_cutoff": round(low, 3),
        f"above_{above:g}_hz": round(high, 3),
        f"below_cutoff_of_below_{above:g}_hz": round(low / (1.0 - high), 3),
    }
    if comb:
        near = sum(power[np.abs(f - k * comb) < 1.5].sum() for k in range(1, 6))
        out[f"comb_{comb:g}_hz"] = round(near / total, 3)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--above", type=float, default=20.0)
    ap.add_argument("--comb", type=float, default=None)
    ap.add_argument("--column", default=None)
    args = ap.parse_args()
    for run in args.runs:
        print(json.dumps(bands(run, args.above, args.comb, args.column)))


if __name__ == "__main__":
    main()
