#!/usr/bin/env python3
"""The energy balance of a plastic run written before thermo.csv had its q_plastic column.

    python3 bench/plastic_ledger.py RUN_DIR

q_plastic is the hinges' plastic work, a function of their state (src/energy/plasticity.rs,
`PlasticLaw::plastic_work`): kappa (1 - s)/s * sum(cos theta_y - cos phi_c) over the yield angles
phi_c of the last snapshot (state file layout: src/io/state.rs), kappa = 2 k_B / sqrt(3). Prints
W, dE_total, q_bath, q_limit, q_plastic and the balance W - dE - q_bath - q_limit - q_plastic,
relative to W, at the snapshot's step.
"""
import csv
import math
import os
import struct
import sys
import tomllib

import numpy as np


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    run = sys.argv[1]
    with open(os.path.join(run, "config.toml"), "rb") as f:
        cfg = tomllib.load(f)
    mat = cfg["material"]
    if not mat.get("plastic", False):
        sys.exit(f"{run}: an elastic run (q_plastic = 0)")
    kappa = 2.0 / math.sqrt(3.0) * mat["k_bend"]
    s = mat["hardening"]
    theta_y = math.radians(mat["yield_angle_deg"])
    snaps = sorted(os.listdir(os.path.join(run, "snapshots")))
    path = os.path.join(run, "snapshots", snaps[-1])
    b = open(path, "rb").read()
    step, n, m = struct.unpack_from("<QQQ", b, 48)
    phi_c = np.frombuffer(b, "<f8", count=m, offset=136 + 48 * n + 8 * m)
    q_plastic = kappa * (1.0 - s) / s * float(np.sum(math.cos(theta_y) - np.cos(phi_c)))
    rows = list(csv.DictReader(open(os.path.join(run, "thermo.csv"))))
    row = next(r for r in rows if int(r["step"]) == step)
    de = float(row["e_total"]) - float(rows[0]["e_total"])
    w, qb, ql = (float(row[k]) for k in ("w_wall", "q_bath", "q_limit"))
    rest = w - de - qb - ql - q_plastic
    print(f"{run} at step {step}: W = {w:.6e}, dE_total = {de:.6e}, q_bath = {qb:.6e}, "
          f"q_limit = {ql:.3e}, q_plastic = {q_plastic:.6e} ({q_plastic / w:.3f} of W)")
    print(f"W - dE - q_bath - q_limit - q_plastic = {rest:.4e} ({rest / w:+.2e} of W)")


if __name__ == "__main__":
    main()
