#!/usr/bin/env python3
"""Compares the D1-P* curves of the wall-speed study (bench/wall_speed/run.sh).

Reads OUT/speed_*/analysis/density.csv (written by `crumple analyze`) and OUT/speed_*/thermo.csv,
and prints, at each snapshot density, P* of every speed and its ratio to the slowest speed's,
plus the steps and wall-clock time each run took. Usage: summary.py OUT_DIR
"""
import csv
import sys
from pathlib import Path


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/wall_speed")
    runs = sorted(out.glob("speed_*"), key=lambda p: -float(p.name.split("_")[1]))
    if not runs:
        sys.exit(f"no speed_* runs in {out}")
    curves = {}
    for r in runs:
        d = rows(r / "analysis" / "density.csv")
        curves[r.name] = {round(float(x["d1"]), 2): float(x["p_star"]) for x in d}
        t = rows(r / "thermo.csv")
        print(f"{r.name}: {t[-1]['step']} steps")
    ref = runs[-1].name
    names = [r.name for r in runs]
    print("\n| D1 | " + " | ".join(f"P* ({n.split('_')[1]})" for n in names)
          + " | " + " | ".join(f"ratio {n.split('_')[1]}/{ref.split('_')[1]}" for n in names[:-1]) + " |")
    print("|---" * (2 * len(names)) + "|")
    for d1 in sorted(curves[ref]):
        if d1 < 0.02 or curves[ref][d1] <= 0:
            continue
        ps = [curves[n].get(d1) for n in names]
        if any(p is None for p in ps):
            continue
        ratios = [p / curves[ref][d1] for p in ps[:-1]]
        print(f"| {d1:.2f} | " + " | ".join(f"{p:.4g}" for p in ps) + " | "
              + " | ".join(f"{x:.3f}" for x in ratios) + " |")


if __name__ == "__main__":
    main()
