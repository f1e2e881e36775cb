#!/usr/bin/env python3
"""Automatic power-law windows of a run's D against P*, under two rules.

    python3 bench/window_rules.py RUN_DIR [RUN_DIR ...]

For the series d1 and d2 (RUN_DIR/analysis/density.csv, written by `crumple analyze`) and d1_thermo
(RUN_DIR/thermo.csv), with the criteria of `crumple analyze` (src/analysis/fit.rs: at least 5
points, RMS residual of ln D at most 0.03, slope > 0, slope x ln-span >= 0.1, R^2 >= 0.9), prints

  widest: the widest window in ln P* (crumple's rule), and
  lower:  the widest window that starts in the lower half of the series' ln P* range,

each with its P* range, points and alpha = s/(3 - 2s). Runs with a cup (E_stretch/E_bend > 5 below
D1 = 0.25) are not filtered here: use it on runs without one. Reads CSV only; needs numpy.
"""
import csv
import math
import sys

import numpy as np

MIN_POINTS, TOL, MIN_R2, MIN_LN_D_CHANGE = 5, 0.03, 0.9, 0.1


def windows(x, y):
    """All qualifying windows (span, i, j, slope) of the sorted points x, y (ln P*, ln D)."""
    n = len(x)
    cx, cy = np.concatenate([[0], np.cumsum(x)]), np.concatenate([[0], np.cumsum(y)])
    cxx, cxy = np.concatenate([[0], np.cumsum(x * x)]), np.concatenate([[0], np.cumsum(x * y)])
    cyy = np.concatenate([[0], np.cumsum(y * y)])
    out = []
    for i in range(n):
        j = np.arange(i + MIN_POINTS, n + 1)
        if len(j) == 0:
            break
        m = j - i
        sx, sy = cx[j] - cx[i], cy[j] - cy[i]
        sxx, sxy, syy = cxx[j] - cxx[i], cxy[j] - cxy[i], cyy[j] - cyy[i]
        vxx, vxy, vyy = sxx - sx * sx / m, sxy - sx * sy / m, syy - sy * sy / m
        with np.errstate(divide="ignore", invalid="ignore"):
            s = vxy / vxx
            res = np.maximum(vyy - s * vxy, 0.0)
            rms = np.sqrt(res / m)
            r2 = np.where(vyy > 0, 1 - res / vyy, 0.0)
        span = x[j - 1] - x[i]
        ok = (span > 0) & (rms <= TOL) & (s > 0) & (s * span >= MIN_LN_D_CHANGE) & (r2 >= MIN_R2)
        out += [(span[k], i, j[k], s[k]) for k in np.nonzero(ok)[0]]
    return out


def describe(x, w):
    if w is None:
        return "none"
    span, i, j, s = w
    return f"P* {math.exp(x[i]):.3g}-{math.exp(x[j - 1]):.3g}, {j - i} points, alpha {s / (3 - 2 * s):.3f}"


def series(run):
    rows = list(csv.DictReader(open(f"{run}/analysis/density.csv")))
    for col in ("d1", "d2"):
        yield col, [(float(r["p_star"]), float(r[col])) for r in rows]
    rows = list(csv.DictReader(open(f"{run}/thermo.csv")))
    yield "d1_thermo", [(float(r["p_star"]), float(r["d1"])) for r in rows]


for run in sys.argv[1:]:
    for name, pts in series(run):
        pts = sorted((math.log(p), math.log(d)) for p, d in pts if p > 0 and d > 0)
        x, y = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
        w = windows(x, y)
        widest = max(w, default=None)
        lower = max((t for t in w if x[t[1]] - x[0] <= 0.5 * (x[-1] - x[0])), default=None)
        print(f"{run} {name}: widest {describe(x, widest)}; lower {describe(x, lower)}")
