#!/usr/bin/env bash
# The wall-speed study of issue 4: the same R0 = 30 sheet crumpled at wall speeds 0.1, 0.03 and
# 0.01 to D1 = 0.5, then their D1–P* curves compared (overlaid figure and a table of P* ratios).
#   bench/wall_speed/run.sh [OUT_DIR]   (default runs/wall_speed; ~20 CPU-minutes in all)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/runs/wall_speed}
cargo build --release --manifest-path "$root/Cargo.toml" >/dev/null
bin=$root/target/release/crumple
mkdir -p "$out"
for v in 0.1 0.03 0.01; do
  if [ ! -f "$out/speed_$v/snapshots/.done" ]; then
    "$bin" run "$here/speed_$v.toml" --out "$out/speed_$v" --force --quiet
    touch "$out/speed_$v/snapshots/.done"
  fi
done
"$bin" analyze "$out/speed_0.1" "$out/speed_0.03" "$out/speed_0.01" --figures "$out/figures"
python3 "$here/summary.py" "$out"
