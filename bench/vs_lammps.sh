#!/usr/bin/env bash
# crumple against LAMMPS on the same exported model and state, one after the other, same time
# step and neighbour skin: seconds per bead-step of each and their ratio.
#   bench/vs_lammps.sh [CONFIG] [STEPS] [RUN_DIR STEP]
# CONFIG defaults to examples/paper.toml, STEPS to 2000. With RUN_DIR and STEP the state is that
# snapshot of the run (e.g. a crumpled sheet at D1 ≈ 0.1); without, the config's initial sheet.
# Both codes run the model LAMMPS can run: the triangle barrier is switched off in crumple too.
# THREADS (default "1 2") are crumple threads and LAMMPS MPI ranks.
set -euo pipefail
cd "$(dirname "$0")/.."
cfg=${1:-examples/paper.toml}
steps=${2:-2000}
run_dir=${3:-}
state_step=${4:-}
cargo build --release --quiet
bin=$PWD/target/release/crumple
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The same model in both codes: no triangle barrier (LAMMPS has no counterpart), and one fixed
# time step: an adaptive step (examples/paper.toml's) is replaced by the fixed default, since
# LAMMPS runs one dt and the comparison is at the same dt.
awk 'NR == FNR { if (/^\[/) d = /^\[dynamics\]/; if (d && /^adaptive_dt *= *true/) a = 1; next }
     /^\[/ { skip = /^\[triangle_barrier\]/; d = /^\[dynamics\]/ }
     skip { next }
     a && d && /^(adaptive_[a-z_]*|dt) *=/ { next }
     { print }' "$cfg" "$cfg" > "$work/model.toml"
printf '\n[triangle_barrier]\nsigma = 0.0\n' >> "$work/model.toml"
from=()
if [ -n "$run_dir" ]; then from=(--from "$run_dir" --step "$state_step"); fi
"$bin" export lammps "$work/model.toml" --out "$work/lmp" "${from[@]}" > /dev/null
# LAMMPS: the exported script, STEPS steps, thermo only at the end, no trajectory.
sed -e "s/^run .*/run $steps/" -e '/^dump /d' -e '/^dump_modify /d' -e "s/^thermo [0-9]*$/thermo $steps/" \
  "$work/lmp/in.crumple" > "$work/lmp/in.bench"
beads=$(awk '/ atoms$/{print $1; exit}' "$work/lmp/data.lmp")
echo "# $(date -u +%F) $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $cfg, ${run_dir:-initial sheet} ${state_step}, $beads beads, $steps steps"
echo "threads,crumple_s_per_bead_step,lammps_s_per_bead_step,ratio"
for t in ${THREADS:-1 2}; do
  c=$("$bin" --threads "$t" bench "$work/model.toml" --steps "$steps" --json --no-output "${from[@]}" | python3 -c 'import json,sys; print(json.load(sys.stdin)["s_per_bead_step"])')
  if [ "$t" = 1 ]; then lmp_cmd=(lmp); else lmp_cmd=(mpirun --allow-run-as-root --oversubscribe -np "$t" lmp); fi
  (cd "$work/lmp" && "${lmp_cmd[@]}" -in in.bench -log log.bench -screen none -nocite)
  loop=$(awk '/^Loop time of/{print $4}' "$work/lmp/log.bench")
  l=$(python3 -c "print($loop / ($steps * $beads))")
  echo "$t,$c,$l,$(python3 -c "print(round($l / $c, 3))")"
done
