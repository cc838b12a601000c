#!/usr/bin/env python3
"""A raceway's depth from its particles alone, on a measuring grid that stays the same whatever
the gas grid: for comparing runs on different gas grids, where raceway's own `raceway_depth`
is read in each run's own cells.

At every particle snapshot of each run in [T0, T1], the solid fraction is taken in bins of width
W along x from the tuyere's wall (x = 0), over a band of half-height H about the tuyere's axis
(z = Z) and the whole depth of the slot (y), each sphere shared among bins by exact spherical
segments along x and z (its fraction below a plane h above its centre is (r+h)^2 (2r-h)/(4r^3)).
The depth is where the void fraction first falls through THETA going out from the wall,
interpolated linearly between bin centres, as raceway's detection does between its cells (0 when
the first bin is already packed).

usage: tools/particle-depth.py T0 T1 RUN... [--z 0.055] [--width 0.005] [--half 0.01]
       [--theta 0.6] [--depth-y 0.02] [--length 0.15]
Needs numpy. Reads RUN/snapshots/particles.pvd and its .vtp files (raw appended, as raceway
writes them). Prints each run's mean and standard deviation over the snapshots, then each depth.
"""

import argparse
import re
from pathlib import Path

import numpy as np

TYPES = {"Float64": "<f8", "UInt64": "<u8", "Int64": "<i8"}


def read_vtp(path):
    """The point arrays of one of raceway's particle snapshots, by name."""
    raw = Path(path).read_bytes()
    head, _, data = raw.partition(b'<AppendedData encoding="raw">')
    data = data[data.index(b"_") + 1:]
    arrays = {}
    pattern = rb'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d)" format="appended" offset="(\d+)"'
    for m in re.finditer(pattern, head):
        kind, name = m.group(1).decode(), m.group(2).decode()
        components, offset = int(m.group(3)), int(m.group(4))
        size = int(np.frombuffer(data[offset:offset + 8], "<u8")[0])
        values = np.frombuffer(data[offset + 8:offset + 8 + size], TYPES[kind])
        arrays[name] = values.reshape(-1, components) if components > 1 else values
    return arrays


def below(h, r):
    """Fraction of a sphere of radius r below a plane h above its centre."""
    h = np.clip(h, -r, r)
    return (r + h) ** 2 * (2 * r - h) / (4 * r**3)


def depth(path, a):
    """The depth at one snapshot, m."""
    p = read_vtp(path)
    x, r = p["Points"], 0.5 * p["diameter"]
    in_band = below(a.z + a.half - x[:, 2], r) - below(a.z - a.half - x[:, 2], r)
    keep = in_band > 0
    x, r, in_band = x[keep], r[keep], in_band[keep]
    edges = np.arange(0.0, a.length + 1e-12, a.width)
    share = below(edges[None, 1:] - x[:, :1], r[:, None]) - below(edges[None, :-1] - x[:, :1], r[:, None])
    solid = (share * (in_band * 4.0 / 3.0 * np.pi * r**3)[:, None]).sum(0)
    eps = 1.0 - solid / (a.width * 2.0 * a.half * a.depth_y)
    centres = 0.5 * (edges[1:] + edges[:-1])
    if eps[0] <= a.theta:
        return 0.0
    for k in range(1, len(eps)):
        if eps[k] <= a.theta:
            return centres[k - 1] + a.width * (eps[k - 1] - a.theta) / (eps[k - 1] - eps[k])
    return a.length


def depths(run, t0, t1, a):
    """The depth at every particle snapshot of `run` in [t0, t1], mm."""
    snaps = Path(run) / "snapshots"
    found = re.findall(r'timestep="([^"]+)".*?file="([^"]+)"', (snaps / "particles.pvd").read_text())
    chosen = [f for t, f in found if t0 - 1e-6 <= float(t) <= t1 + 1e-6]
    return np.array([depth(snaps / f, a) for f in chosen]) * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("t0", type=float)
    ap.add_argument("t1", type=float)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--z", type=float, default=0.055, help="height of the tuyere's axis, m")
    ap.add_argument("--width", type=float, default=0.005, help="bin width along x, m")
    ap.add_argument("--half", type=float, default=0.01, help="half-height of the band, m")
    ap.add_argument("--theta", type=float, default=0.6, help="void fraction of the cavity's edge")
    ap.add_argument("--depth-y", type=float, default=0.02, help="the slot's depth, m")
    ap.add_argument("--length", type=float, default=0.15, help="the box's length along x, m")
    a = ap.parse_args()
    for run in a.runs:
        d = depths(run, a.t0, a.t1, a)
        spread = d.std(ddof=1) if len(d) > 1 else float("nan")
        each = " ".join(f"{v:.0f}" for v in d)
        print(f"{Path(run).name}: {len(d)} snapshots, depth {d.mean():.1f} ± {spread:.1f} mm ({each})")


if __name__ == "__main__":
    main()
