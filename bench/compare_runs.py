#!/usr/bin/env python3
"""P* of two runs of the same sheet against each other at equal D1.

    python3 bench/compare_runs.py RUN_A RUN_B [D1,D1,...] [HALF_WIDTH]

For each D1 (default 0.01,0.014,0.02,0.03,0.05,0.07,0.1,0.14,0.2,0.3,0.4,0.48), each run's P* is
the least-squares line of ln P* on ln D1 through its thermo rows with |ln D1 - ln D1_0| <
HALF_WIDTH (default 0.05: D1 within ±5%), evaluated at D1_0 (the estimator of
bench/quasi_static.py). Prints D1, the rows used in A and B, P*_A, P*_B and P*_A / P*_B; a run
that has not reached D1 gives an empty field. Used for wall speeds and time steps
(docs/performance.md).
"""
import csv
import math
import sys


def thermo(run):
    with open(f"{run}/thermo.csv", newline="") as f:
        return [
            (math.log(float(r["d1"])), math.log(float(r["p_star"])))
            for r in csv.DictReader(f)
            if float(r["p_star"]) > 0
        ]


def p_star_at(rows, d1, half):
    x0 = math.log(d1)
    near = [(ld - x0, lp) for ld, lp in rows if abs(ld - x0) < half]
    n = len(near)
    if n < 2:
        return n, None
    mx = sum(x for x, _ in near) / n
    my = sum(y for _, y in near) / n
    sxx = sum((x - mx) ** 2 for x, _ in near)
    slope = sum((x - mx) * (y - my) for x, y in near) / sxx if sxx > 0 else 0.0
    return n, math.exp(my - slope * mx)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    a, b = thermo(sys.argv[1]), thermo(sys.argv[2])
    d1s = [0.01, 0.014, 0.02, 0.03, 0.05, 0.07, 0.1, 0.14, 0.2, 0.3, 0.4, 0.48]
    if len(sys.argv) > 3:
        d1s = [float(x) for x in sys.argv[3].split(",")]
    half = float(sys.argv[4]) if len(sys.argv) > 4 else 0.05
    print("d1,rows_a,rows_b,p_star_a,p_star_b,ratio")
    for d in d1s:
        (na, pa), (nb, pb) = p_star_at(a, d, half), p_star_at(b, d, half)
        ratio = f"{pa / pb:.3f}" if pa and pb else ""
        fa = f"{pa:.4g}" if pa else ""
        fb = f"{pb:.4g}" if pb else ""
        print(f"{d},{na},{nb},{fa},{fb},{ratio}")


if __name__ == "__main__":
    main()
