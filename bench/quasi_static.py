#!/usr/bin/env python3
"""How far a run under the moving wall is from quasi-static: its P* at the densities of the
relaxed levels of a pressure-controlled run of the same sheet.

    python3 bench/quasi_static.py SPEED_RUN PRESSURE_RUN [HALF_WIDTH]

For every level of PRESSURE_RUN/levels.csv (relaxed: P* the mean over the level's last
level_average_steps, D1 the mean over the same steps), the speed run's P* at that D1 is the
least-squares line of ln P* on ln D1 through its thermo rows with |ln D1 - ln D1_level| <
HALF_WIDTH (default 0.05, D1 within ±5%; each thermo row averages the pressure over its own
interval), evaluated at the level's D1. Prints one row per level: P*_level, D1, rows used,
P*_speed, the ratio P*_speed / P*_level, the local slope s = dlnD1/dlnP* of the relaxed levels
and the relative difference of D1 at equal P* it implies.
"""
import csv
import math
import sys


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    speed, pressure = sys.argv[1], sys.argv[2]
    half = float(sys.argv[3]) if len(sys.argv) > 3 else 0.05
    thermo = [
        (math.log(float(r["d1"])), math.log(float(r["p_star"])))
        for r in rows(f"{speed}/thermo.csv")
        if float(r["p_star"]) > 0 and r.get("phase", "") not in ("finished",)
    ]
    levels = [
        (float(r["p_star"]), float(r["d1_mean"])) for r in rows(f"{pressure}/levels.csv")
    ]
    print("p_star_level,d1_level,rows,p_star_speed,ratio,slope_s,d1_rel_at_equal_p")
    for k, (p, d) in enumerate(levels):
        x0 = math.log(d)
        near = [(ld - x0, lp) for ld, lp in thermo if abs(ld - x0) < half]
        if len(near) < 2:
            print(f"{p:.4g},{d:.4f},{len(near)},,,,")
            continue
        n = len(near)
        mx = sum(x for x, _ in near) / n
        my = sum(y for _, y in near) / n
        sxx = sum((x - mx) ** 2 for x, _ in near)
        slope = sum((x - mx) * (y - my) for x, y in near) / sxx if sxx > 0 else 0.0
        ps = math.exp(my - slope * mx)
        # Local slope s = dlnD/dlnP* of the relaxed levels (central where possible).
        lo, hi = max(k - 1, 0), min(k + 1, len(levels) - 1)
        (p0, d0), (p1, d1) = levels[lo], levels[hi]
        s = math.log(d1 / d0) / math.log(p1 / p0) if hi > lo else float("nan")
        print(
            f"{p:.4g},{d:.4f},{n},{ps:.4g},{ps / p:.3f},{s:.3f},"
            f"{(p / ps) ** s - 1:+.3f}"
        )


if __name__ == "__main__":
    main()
