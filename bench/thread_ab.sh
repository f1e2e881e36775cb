#!/bin/bash
# Alternating A/B timing of two crumple binaries on one and two threads.
#   bench/thread_ab.sh OLD_BINARY NEW_BINARY [ROUNDS] > FILE; python3 bench/thread_ab_summary.py FILE
# States: the initial sheet of examples/paper.toml (its adaptive dt) and, when runs/paper exists
# (the speed-0.1 paper run of docs/density.md), its snapshots at D1 = 0.1 and 0.3.
# One line per timing: round, state, OLD|NEW, threads, then the bench row's s/bead-step and
# phases (neighbour, bonded, WCA, wall, integrate). STEPS (default 1000) sets the steps.
set -euo pipefail
OLD=$1; NEW=$2; ROUNDS=${3:-5}; STEPS=${STEPS:-1000}
STATES="flat"
[ -d runs/paper/snapshots ] && STATES="flat 492338 553943"
for r in $(seq "$ROUNDS"); do
  for st in $STATES; do
    if [ "$st" = flat ]; then
      A="bench examples/paper.toml --steps $STEPS --no-output"
    else
      A="bench runs/paper/config.toml --from runs/paper --step $st --steps $STEPS --no-output"
    fi
    for t in 1 2; do
      for b in OLD NEW; do
        bin=${!b}
        # shellcheck disable=SC2086
        line=$("$bin" --threads "$t" $A 2>&1 | grep -E "^(runs|examples)" | tail -1)
        echo "$r $st $b $t $(echo "$line" | awk '{print $6, $7, $8, $9, $10, $11}')"
      done
    done
  done
done
