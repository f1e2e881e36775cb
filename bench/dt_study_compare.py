#!/usr/bin/env python3
"""P* at fixed D1 of the larger-step runs (bench/dt_study.sh, runs/dt2) against the default runs
of the robustness sweep (runs/robustness): ratio of the seed means and its size in standard errors.
   python3 bench/dt_study_compare.py R0 FACTOR SEEDS   (from the checkout)"""
import os
import csv, glob, sys
import numpy as np
def curve(path):
    rows=list(csv.DictReader(open(path)))
    return np.array([float(r['d1']) for r in rows]), np.array([float(r['p_star']) for r in rows])
def at(c,d):
    x,p=c; g=np.linspace(d*0.95,min(d*1.05,x.max()),21); return float(np.mean(np.interp(g,x,p)))
os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'runs'))
r0=sys.argv[1]; f=sys.argv[2]; seeds=sys.argv[3]
print(f"R0 = {r0}, dt factor {f} against the default, seeds 1–{seeds}")
print("| k_B | sheet | D1 = 0.1 | 0.2 | 0.3 | 0.4 | 0.48 |"); print("|---|---|---|---|---|---|---|")
for kb in ['1000','100']:
  for pl,plname in [('false','elastic'),('true','plastic')]:
    f1=[curve(p) for p in sorted(glob.glob(f'robustness/r{r0}_kb{kb}_{plname}_s[1-{seeds}]/thermo.csv'))]
    f2=[curve(p) for p in sorted(glob.glob(f'dt2/r{r0}_kb{kb}_{pl}_s[1-{seeds}]_f{f}/thermo.csv'))]
    if len(f1)<2 or len(f2)<2: continue
    cells=[]
    for d in [0.1,0.2,0.3,0.4,0.48]:
        a=[at(c,d) for c in f1]; b=[at(c,d) for c in f2]
        ma,mb=np.mean(a),np.mean(b); sa=np.std(a,ddof=1)/len(a)**.5; sb=np.std(b,ddof=1)/len(b)**.5
        cells.append(f"{mb/ma:.2f} ({(mb-ma)/np.hypot(sa,sb):+.1f}σ)")
    print(f"| {kb} | {plname} | "+" | ".join(cells)+" |")
