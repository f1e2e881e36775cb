#!/bin/bash
# The model-choice comparison of docs/density.md ("Which model choices reproduce the paper"):
# seven variants of bench/model_choices_base.toml (R0 = 60, k_B = 1000, elastic), three seeds
# each, run two at a time on one thread each, then analysed seed by seed together.
#
#   bench/model_choices.sh OUT_DIR [CRUMPLE_BINARY]
#   python3 bench/model_choices_table.py OUT_DIR
#
# Resumable: a finished run (its log says "finished:") is skipped, an interrupted one resumed
# from its checkpoint. About 15 core-minutes a run on an AMD EPYC (AVX2).
set -euo pipefail
out=$(realpath -m "$1"); bin=$(realpath "${2:-target/release/crumple}")
base=$(realpath "$(dirname "$0")/model_choices_base.toml")
mkdir -p "$out"
variants='default|
eps10|[self_avoidance]\nepsilon = 10.0
eps1|[self_avoidance]\nepsilon = 1.0
wallh|[wall]\nsigma = 0.9
flat|[dynamics]\nwaviness = 0.0
nobarrier|[triangle_barrier]\nsigma = 0.0
nolimit|[dynamics]\nmax_step = 0.0'
one() { # variant seed
  local v=$1 s=$2 d="$out/$1_s$2" extra
  [ -f "$d.log" ] && grep -q "^finished:" "$d.log" && return 0
  extra=$(printf '%s\n' "$variants" | grep "^$v|" | cut -d'|' -f2-)
  python3 - "$base" "$extra" "$s" > "$d.toml" <<'PY'
import re, sys
base, extra, seed = open(sys.argv[1]).read(), sys.argv[2].replace('\\n', '\n'), sys.argv[3]
tables, cur = {}, None
for line in extra.splitlines():
    m = re.match(r'\[(.*)\]', line)
    if m:
        cur = m.group(1); tables.setdefault(cur, []); continue
    if line.strip():
        tables[cur].append(line)
tables.setdefault('dynamics', []).append(f'seed = {seed}')
out = []
for line in base.splitlines():
    out.append(line)
    m = re.match(r'\[(.*)\]', line)
    if m and m.group(1) in tables:
        out += tables.pop(m.group(1))
for t, ls in tables.items():
    out += [f'[{t}]'] + ls
print('\n'.join(out))
PY
  if ls "$d"/checkpoints/*.ckpt >/dev/null 2>&1; then
    nice -n 10 "$bin" --threads 1 run --resume "$d" --quiet >> "$d.log" 2>&1
  else
    rm -rf "$d"
    nice -n 10 "$bin" --threads 1 run "$d.toml" --out "$d" --quiet > "$d.log" 2>&1
  fi
}
names=$(printf '%s\n' "$variants" | cut -d'|' -f1)
for s in 1 2 3; do for v in $names; do
  one "$v" "$s" &
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do wait -n || true; done
done; done
wait
for v in $names; do
  "$bin" analyze "$out/${v}_s1" "$out/${v}_s2" "$out/${v}_s3" --figures "$out/fig_$v" > "$out/an_$v.log" 2>&1
done
