#!/usr/bin/env bash
# The scaling figure of docs/performance.md: time per bead-step against N for the size series
# (flat-r30, flat-r60, flat-r130, flat-r260: the paper's model, only R0 differs) on 1 and 2
# threads, each state and thread count in its own process, output at the default intervals.
#   bench/scaling.sh [STEPS] [PNG]      (defaults 2000, docs/figures/scaling.png)
# Writes PNG, SVG and CSV (the data) and prints the table; THREAD_COUNTS (default "1,2").
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-2000}
png=${2:-docs/figures/scaling.png}
cargo build --release --quiet
echo "# $(date -u '+%F %H:%M UTC') $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $steps steps"
target/release/crumple bench --state size-series --steps "$steps" \
  --thread-counts "${THREAD_COUNTS:-1,2}" --plot "$png"
