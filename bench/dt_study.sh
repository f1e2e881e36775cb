#!/usr/bin/env bash
# Larger time steps: R0 runs to D1 = 0.5 at dt = F × the default (0.25·dt_max), k_B and
# plastic as the robustness sweep (bench/robustness.sh), one thread; a CSV row per run. Compare
# their P*–D1 with the default runs of the sweep by bench/dt_study_compare.py.
#   F=2 bench/dt_study.sh > runs/dt2/results_f2.csv
#   R0=60 KBS=1000 SEEDS=3 F=2 bench/dt_study.sh > runs/dt2/results_r60_f2.csv
#   python3 bench/dt_study_compare.py 30 2 5        (R0, F, seeds; run from the checkout)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
work=runs/dt2
mkdir -p "$work"
cp target/release/crumple "$work/crumple.new" && mv -f "$work/crumple.new" "$work/crumple"
f=${F:-2}
r0=${R0:-30}
echo "r0,k_bend,plastic,seed,factor,dt,status,steps,final_d1,seconds,error"
for kb in ${KBS:-1000 100}; do for plastic in false true; do for seed in $(seq "${SEEDS:-5}"); do
  name=r${r0}_kb${kb}_${plastic}_s${seed}_f${f}
  # The default dt of this model, from crumple itself.
  printf '[sheet]\nr0 = %s\n[material]\nk_bend = %s\nplastic = %s\n[dynamics]\nseed = %s\n[stop]\nd1 = 0.5\n' \
    "$r0" "$kb" "$plastic" "$seed" > "$work/$name.toml"
  dt0=$("$work/crumple" info "$work/$name.toml" | sed -n 's/.*dt = \([0-9.e-]*\).*/\1/p' | head -1)
  dt=$(python3 -c "print($dt0 * $f)")
  printf '[sheet]\nr0 = %s\n[material]\nk_bend = %s\nplastic = %s\n[dynamics]\nseed = %s\ndt = %s\n[stop]\nd1 = 0.5\n[output]\nthermo_every = 1000\nsnapshot_every = 1000000\ncheckpoint_every = 1000000\n' \
    "$r0" "$kb" "$plastic" "$seed" "$dt" > "$work/$name.toml"
  start=$(date +%s)
  if msg=$("$work/crumple" --threads 1 run "$work/$name.toml" --out "$work/$name" --force --quiet 2>&1); then st=reached; else st=crashed; fi
  last=$(tail -1 "$work/$name/thermo.csv" | cut -d, -f1,6)
  why=$(printf '%s' "$msg" | grep -o 'error: .*' | head -1 | cut -c1-150 | tr ',' ';' || true)
  echo "$r0,$kb,$plastic,$seed,$f,$dt,$st,$last,$(( $(date +%s) - start )),$why"
done; done; done
