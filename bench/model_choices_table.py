#!/usr/bin/env python3
"""The model-choice comparison of docs/density.md as one table.

    python3 bench/model_choices_table.py DIR [--csv OUT.csv]

DIR holds the runs VARIANT_sSEED/ of bench/model_choices.sh, each analysed by `crumple analyze`
with its seeds together (figures in DIR/fig_VARIANT/). For each variant, over its seeds: alpha
from D1 (thermo rows) and from D2 (snapshots) with the P* where each window ends, P* at
D1 = 0.1, 0.2 and 0.3, D2 and the wedged fraction at D1 = 0.3 and 0.4, and the D1 where the run
ended; mean and standard error over the seeds. Reads CSV only (no numpy needed).
"""
import csv
import math
import os
import sys


def mean_se(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    if not xs:
        return None, None, 0
    m = sum(xs) / len(xs)
    se = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs)) if len(xs) > 1 else float("nan")
    return m, se, len(xs)


def fmt(m, se, n, digits=3):
    if m is None:
        return "–"
    if n < 2:
        return f"{m:.{digits}f} (1 run)"
    return f"{m:.{digits}f} ± {se:.{digits}f}"


def at_d1(rows, d1, key):
    for r in rows:
        if abs(float(r["d1"]) - d1) < 1e-3:
            return float(r[key])
    return None


def main():
    root = sys.argv[1]
    out_csv = sys.argv[sys.argv.index("--csv") + 1] if "--csv" in sys.argv else None
    variants = sorted({d.rsplit("_s", 1)[0] for d in os.listdir(root) if "_s" in d and os.path.isdir(os.path.join(root, d)) and not d.startswith("fig_")})
    order = ["default", "eps10", "eps1", "wallh", "flat", "nobarrier", "nolimit"]
    variants = [v for v in order if v in variants] + [v for v in variants if v not in order]
    table = []
    for v in variants:
        fits_path = os.path.join(root, f"fig_{v}", "fits.csv")
        if not os.path.exists(fits_path):
            continue
        fits = list(csv.DictReader(open(fits_path)))
        seeds = sorted({f["run"] for f in fits} | {os.path.join(root, d) for d in os.listdir(root) if d.startswith(v + "_s") and not d.endswith((".toml", ".log"))})
        rec = {"variant": v}
        cols = {}
        for run in seeds:
            name = os.path.basename(run.rstrip("/"))
            dens_path = os.path.join(root, name, "analysis", "density.csv")
            if not os.path.exists(dens_path):
                continue
            rows = list(csv.DictReader(open(dens_path)))
            f = {x["density"]: x for x in fits if os.path.basename(x["run"].rstrip("/")) == name}
            def g(d, k):
                return float(f[d][k]) if d in f else None
            vals = {
                "alpha_d1": g("d1_thermo", "alpha"), "p_end_d1": g("d1_thermo", "p_max"),
                "alpha_d2": g("d2", "alpha"), "p_end_d2": g("d2", "p_max"),
                "p_at_0.1": at_d1(rows, 0.1, "p_star"), "p_at_0.2": at_d1(rows, 0.2, "p_star"),
                "p_at_0.3": at_d1(rows, 0.3, "p_star"),
                "d2_at_0.3": at_d1(rows, 0.3, "d2"), "wedged_at_0.3": at_d1(rows, 0.3, "v_wedged_frac"),
                "wedged_at_0.4": at_d1(rows, 0.4, "v_wedged_frac"), "d1_end": max(float(r["d1"]) for r in rows),
            }
            for k, x in vals.items():
                cols.setdefault(k, []).append(x)
        for k, xs in cols.items():
            rec[k] = mean_se(xs)
        table.append(rec)
    keys = ["alpha_d1", "p_end_d1", "alpha_d2", "p_end_d2", "p_at_0.1", "p_at_0.2", "p_at_0.3", "d2_at_0.3", "wedged_at_0.3", "wedged_at_0.4", "d1_end"]
    print("| variant | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for rec in table:
        cells = []
        for k in keys:
            m, se, n = rec.get(k, (None, None, 0))
            digits = 4 if k.startswith("wedged") else 3
            cells.append(fmt(m, se, n, digits))
        print(f"| {rec['variant']} | " + " | ".join(cells) + " |")
    if out_csv:
        with open(out_csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["variant"] + [f"{k}{s}" for k in keys for s in ("", "_se", "_n")])
            for rec in table:
                w.writerow([rec["variant"]] + [x for k in keys for x in rec.get(k, (None, None, 0))])


main()
