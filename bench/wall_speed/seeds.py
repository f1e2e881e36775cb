#!/usr/bin/env python3
"""Summary of bench/wall_speed/seeds.sh: per wall speed, P* at equal D1 averaged over seeds.

    python3 bench/wall_speed/seeds.py OUT_DIR [D1,D1,...] [REFERENCE_SPEED] [HALF_WIDTH]

Runs are OUT_DIR/r{R0}_v{speed}_s{seed}{tag}/ (finished ones, marked .done; a tag such as
`_adaptive` makes a series of its own, labelled `{speed}{tag}`). For each D1 (default
0.03,0.05,0.07,0.1,0.14,0.2,0.3,0.4,0.48) and run, P* is the local least-squares estimate of
bench/compare_runs.py (thermo rows with |ln D1 − ln D1_0| < HALF_WIDTH, default 0.05; a fast wall
in a small ball may leave fewer than two rows that close: 0.08 then). Prints, per speed and D1, the number of
seeds, the geometric mean P* and the standard error of ln P* over seeds, and the ratio of the
geometric mean to that of the reference series (a label such as 0.03 or 0.03_adaptive; default
the slowest untagged speed) with its standard error (in units of the ratio).
"""
import collections
import math
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from compare_runs import p_star_at, thermo  # noqa: E402


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    d1s = [0.03, 0.05, 0.07, 0.1, 0.14, 0.2, 0.3, 0.4, 0.48]
    if len(sys.argv) > 2 and sys.argv[2]:
        d1s = [float(x) for x in sys.argv[2].split(",")]
    runs = collections.defaultdict(list)
    for name in sorted(os.listdir(out)):
        m = re.fullmatch(r"r([\d.]+)_v([\d.]+)_s(\d+)(\w*)", name)
        if m and os.path.exists(os.path.join(out, name, ".done")):
            runs[(float(m.group(2)), m.group(4))].append(thermo(os.path.join(out, name)))
    if not runs:
        sys.exit(f"no finished runs in {out}")
    speeds = sorted(runs, key=lambda k: (-k[0], k[1]))
    label = lambda k: f"{k[0]:g}{k[1]}"  # noqa: E731
    half = float(sys.argv[4]) if len(sys.argv) > 4 else 0.05
    if len(sys.argv) > 3 and sys.argv[3]:
        slow = next((k for k in speeds if label(k) == sys.argv[3]), None)
        if slow is None:
            sys.exit(f"no series {sys.argv[3]}; have {', '.join(label(k) for k in speeds)}")
    else:
        slow = [k for k in speeds if not k[1]][-1]

    def stats(speed, d1):
        logs = [math.log(p) for _, p in (p_star_at(t, d1, half) for t in runs[speed]) if p]
        if not logs:
            return 0, None, None
        se = statistics.stdev(logs) / math.sqrt(len(logs)) if len(logs) > 1 else float("nan")
        return len(logs), statistics.fmean(logs), se

    print("speed,d1,seeds,p_star_geomean,se_ln_p,ratio_to_reference,ratio_se")
    for v in speeds:
        for d in d1s:
            n, m, se = stats(v, d)
            if m is None:
                print(f"{label(v)},{d},0,,,,")
                continue
            ns, ms, ses = stats(slow, d)
            ratio, rse = "", ""
            if ms is not None:
                r = math.exp(m - ms)
                e = math.sqrt((se if n > 1 else 0) ** 2 + (ses if ns > 1 else 0) ** 2)
                ratio, rse = f"{r:.3f}", f"{r * e:.3f}"
            print(f"{label(v)},{d},{n},{math.exp(m):.4g},{se:.3f},{ratio},{rse}")

    def curve(speed):
        means = []
        for t in runs[speed]:
            ps = [p_star_at(t, d, half)[1] for d in d1s]
            if all(ps):
                means.append(statistics.fmean(math.log(p) for p in ps))
        if not means:
            return 0, None, None
        se = statistics.stdev(means) / math.sqrt(len(means)) if len(means) > 1 else float("nan")
        return len(means), statistics.fmean(means), se

    print()
    print("speed,curve_d1,seeds,curve_seed_sd,ratio_to_reference,ratio_se")
    ns, ms, ses = curve(slow)
    for v in speeds:
        n, m, se = curve(v)
        if m is None or ms is None:
            print(f"{label(v)},{d1s[0]}-{d1s[-1]},{n},,,")
            continue
        sd = se * math.sqrt(n) if n > 1 else float("nan")
        r = math.exp(m - ms)
        e = math.sqrt((se if n > 1 else 0) ** 2 + (ses if ns > 1 else 0) ** 2)
        print(f"{label(v)},{d1s[0]}-{d1s[-1]},{n},{sd:.3f},{r:.3f},{r * e:.3f}")


if __name__ == "__main__":
    main()
