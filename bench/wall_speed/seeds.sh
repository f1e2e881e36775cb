#!/usr/bin/env bash
# Wall speeds with several seeds: the same sheet (R0, k_B = 1000, elastic) crumpled to D1 = 0.5 at
# each speed with each seed, two one-thread runs at a time; then P* at equal D1, mean and
# standard error over the seeds, as ratios to the slowest speed (bench/wall_speed/seeds.py).
#   R0=60 SPEEDS="0.1 0.03" SEEDS="1 2 3" bench/wall_speed/seeds.sh [OUT_DIR]
# (default runs/wall_speed_seeds; R0 = 60 costs ~3 CPU-minutes per seed at 0.1, ~10 at 0.03).
# DYNAMICS="adaptive_dt = true" TAG=_adaptive adds lines to [dynamics] and a suffix to the names.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/runs/wall_speed_seeds}
R0=${R0:-60}; SPEEDS=${SPEEDS:-"0.1 0.03"}; SEEDS=${SEEDS:-"1 2 3"}; JOBS=${JOBS:-2}
DYNAMICS=${DYNAMICS:-}; TAG=${TAG:-}
cargo build --release --manifest-path "$root/Cargo.toml" >/dev/null
bin=$root/target/release/crumple
mkdir -p "$out"
jobs=()
for v in $SPEEDS; do
  for s in $SEEDS; do
    name="r${R0}_v${v}_s${s}${TAG}"
    cat > "$out/$name.toml" <<TOML
[sheet]
r0 = $R0
[material]
k_bend = 1000.0
[wall]
speed = $v
[dynamics]
seed = $s
$DYNAMICS
[stop]
d1 = 0.5
[output]
snapshot_every = 0
snapshot_d1 = [0.1, 0.3, 0.5]
formats = ["state"]
checkpoint_every = 100000
TOML
    [ -f "$out/$name/.done" ] || jobs+=("$name")
  done
done
[ ${#jobs[@]} -eq 0 ] || printf '%s\n' "${jobs[@]}" | xargs -P "$JOBS" -I{} sh -c \
  "'$bin' --threads 1 run '$out/{}.toml' --out '$out/{}' --force --quiet && touch '$out/{}/.done'"
python3 "$here/seeds.py" "$out"
