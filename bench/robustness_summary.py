#!/usr/bin/env python3
"""Summarises a robustness sweep: per group, runs reaching D1 = 0.5, runs that went through an
axisymmetric cup (E_stretch > 10 E_bend somewhere below D1 = 0.2) and runs in which the
displacement limit acted once the wall presses (D1 > 0.02). Reads docs/robustness_runs.csv and runs/robustness/*/thermo.csv.
    python3 bench/robustness_summary.py [CSV] [RUNS_DIR]"""
import csv, sys, os
from collections import defaultdict

table = sys.argv[1] if len(sys.argv) > 1 else "docs/robustness_runs.csv"
runs = sys.argv[2] if len(sys.argv) > 2 else "runs/robustness"
groups = defaultdict(lambda: [0, 0, 0, 0])
for r in csv.DictReader(open(table)):
    key = (int(r["r0"]), float(r["k_bend"]), r["plastic"])
    g = groups[key]
    g[0] += 1
    g[1] += r["status"] == "reached"
    name = f"r{r['r0']}_kb{r['k_bend']}_{'plastic' if r['plastic'] == 'true' else 'elastic'}_s{r['seed']}"
    path = os.path.join(runs, name, "thermo.csv")
    if os.path.exists(path):
        rows = list(csv.DictReader(open(path)))
        if any(float(x["e_stretch"]) > 10 * float(x["e_bend"]) for x in rows if 0.02 < float(x["d1"]) < 0.2):
            g[2] += 1
        # After the initial relaxation (D1 > 0.02, the wall has started to press).
        if sum(int(x["limited"]) for x in rows if float(x["d1"]) > 0.02) > 0:
            g[3] += 1
print("| R0 | k_B | plastic | reached D1 = 0.5 | went through a cup | displacement limit acted after D1 = 0.02 |")
print("|---|---|---|---|---|---|")
for (r0, kb, pl), (n, ok, cup, lim) in sorted(groups.items()):
    print(f"| {r0} | {kb:g} | {pl} | {ok}/{n} | {cup} | {lim} |")
