#!/usr/bin/env python3
"""Statistics of a raceway run's series.csv over a time window, for the validation notes.

    python3 tools/series-stats.py runs/lab-d8mm [--from 1.0] [--to T] [--tuyere 0.008 --rf 1650]

Prints, over the window: the mean, standard deviation and dominant periods (the three largest
peaks of the discrete Fourier spectrum of the detrended signal) of the tap pressure; the mean and
spread of the kinetic energy and of the raceway's depth, height and volume; the correlation of
the tap pressure with the kinetic energy over 20 ms means, less their linear trends (the paper's
long-term fluctuations);
how often the burden descent stopped and how often the raceway was closed (depth zero); the depth from Nomura's correlation D_R/D_T = 0.315 RF^0.587
when --tuyere and --rf are given. Standard library only, so it runs on a clean machine; until
`raceway analyze` exists this is the analysis of record.
"""

import argparse
import cmath
import csv
import math
import os
import statistics


def spectrum_peaks(t, x, count=3, shortest=0.01):
    """Periods (s) of the `count` largest local maxima of |DFT| of x sampled at times t, its
    linear trend removed."""
    n = len(x)
    dt = (t[-1] - t[0]) / (n - 1)
    y = detrend(t, x)
    power = []
    for k in range(1, n // 2):
        period = n * dt / k
        if period < shortest:
            break
        w = -2j * math.pi * k / n
        s = sum(v * cmath.exp(w * j) for j, v in enumerate(y))
        power.append((period, abs(s) ** 2))
    peaks = [
        power[i]
        for i in range(len(power))
        if (i == 0 or power[i][1] > power[i - 1][1])
        and (i == len(power) - 1 or power[i][1] >= power[i + 1][1])
    ]
    peaks.sort(key=lambda p: -p[1])
    total = sum(p for _, p in power) or 1.0
    return [(period, p / total) for period, p in peaks[:count]]


def moving_mean(x, width):
    """Centred moving mean over `width` samples (shorter at the ends)."""
    h = width // 2
    return [statistics.fmean(x[max(0, i - h) : i + h + 1]) for i in range(len(x))]


def detrend(t, x):
    """x less its least-squares line in t, so that a slow drift does not pass for a fluctuation."""
    mt, mx = statistics.fmean(t), statistics.fmean(x)
    stt = sum((a - mt) ** 2 for a in t)
    slope = sum((a - mt) * (b - mx) for a, b in zip(t, x)) / stt if stt > 0 else 0.0
    return [b - mx - slope * (a - mt) for a, b in zip(t, x)]


def correlation(x, y):
    """Pearson's r of two equally long series (0 when one of them is constant)."""
    mx, my = statistics.fmean(x), statistics.fmean(y)
    sxy = sum((a - mx) * (b - my) for a, b in zip(x, y))
    sxx = sum((a - mx) ** 2 for a in x)
    syy = sum((b - my) ** 2 for b in y)
    return sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else 0.0


def describe(name, values, unit):
    mean = statistics.fmean(values)
    sd = statistics.pstdev(values)
    print(
        f"{name:<16} mean {mean:.4g} {unit}, std {sd:.3g} {unit}, "
        f"min {min(values):.4g}, max {max(values):.4g}"
    )
    return mean, sd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--from", dest="start", type=float, default=1.0)
    ap.add_argument("--to", dest="end", type=float, default=math.inf)
    ap.add_argument("--tuyere", type=float)
    ap.add_argument("--rf", type=float)
    a = ap.parse_args()
    with open(os.path.join(a.run, "series.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f) if a.start <= float(r["time"]) <= a.end]
    if len(rows) < 4:
        raise SystemExit(f"{a.run}: fewer than 4 rows between {a.start} and {a.end} s")
    col = lambda k: [float(r[k]) for r in rows]
    t = col("time")
    print(f"{a.run}: {len(rows)} rows, t = {t[0]:.4f} .. {t[-1]:.4f} s")
    for key in [k for k in rows[0] if k.startswith("pressure_")]:
        describe(key, col(key), "Pa")
        peaks = spectrum_peaks(t, col(key))
        print(
            "  dominant periods "
            + ", ".join(f"{p:.3f} s ({share:.0%} of the power)" for p, share in peaks)
        )
    describe("kinetic_energy", col("kinetic_energy"), "J")
    # The paper's long-term fluctuations (its Figs. 7 and 9): tap pressure against kinetic energy,
    # both averaged over 20 ms so that the short-term part drops out.
    width = max(1, round(0.02 / ((t[-1] - t[0]) / (len(t) - 1))))
    taps = [k for k in rows[0] if k.startswith("pressure_")]
    if taps:
        r = correlation(
            detrend(t, moving_mean(col(taps[0]), width)),
            detrend(t, moving_mean(col("kinetic_energy"), width)),
        )
        print(f"{taps[0]} against kinetic_energy, 20 ms means, detrended: r = {r:+.2f}")
    if "raceway_depth" in rows[0]:
        depth = col("raceway_depth")
        describe("raceway_depth", depth, "m")
        describe("raceway_height", col("raceway_height"), "m")
        describe("raceway_volume", col("raceway_volume"), "m^3")
        describe("burden_descent", col("burden_descent"), "m/s")
        descent = moving_mean(col("burden_descent"), width)
        mean_descent = statistics.fmean(descent)
        if mean_descent > 0.0:
            stopped = sum(1 for v in descent if v < 0.1 * mean_descent) / len(descent)
            print(
                f"burden descent   stopped (20 ms mean below 10% of its mean) {stopped:.1%} "
                "of the rows"
            )
        closed = sum(1 for d in depth if d <= 0.0) / len(depth)
        print(f"raceway closed   {closed:.1%} of the rows")
        peaks = spectrum_peaks(t, depth)
        print(
            "  depth periods   "
            + ", ".join(f"{p:.3f} s ({share:.0%})" for p, share in peaks)
        )
    if a.tuyere and a.rf:
        print(f"Nomura depth     {a.tuyere * 0.315 * a.rf ** 0.587:.4g} m (RF {a.rf:g})")


if __name__ == "__main__":
    main()
