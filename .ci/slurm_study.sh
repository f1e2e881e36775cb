#!/usr/bin/env bash
# CI: a tiny study on a real single-node Slurm cluster on localhost (Debian's slurmctld, slurmd,
# munge): `crumple study --slurm` writes the scripts, submit.sh submits the array and the
# collection, and the collected study.json must list every run finished and every analysis done.
# Needs root (it installs the packages, writes /etc/slurm/slurm.conf and starts the daemons,
# which it stops again on exit). Every wait has a time limit; on failure the logs are printed.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "$(id -u)" = 0 ] || { echo "slurm_study.sh: needs root" >&2; exit 1; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurmctld slurmd munge slurm-client >/dev/null
fi
cargo build --release --bin crumple -q
crumple=$PWD/target/release/crumple

work=$(mktemp -d /tmp/crumple-slurm.XXXXXX)
chmod 755 "$work"
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)

cleanup() {
  status=$?
  if [ "$status" != 0 ]; then
    echo "--- slurm study failed; logs:" >&2
    for f in /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log "$work"/study/slurm/logs/* \
             "$work"/study/study.json; do
      [ -f "$f" ] && { echo "=== $f" >&2; tail -n 40 "$f" >&2; }
    done
  fi
  scancel --quiet --user=root 2>/dev/null || true
  [ -f /run/slurmd.pid ] && kill "$(cat /run/slurmd.pid)" 2>/dev/null || true
  [ -f /run/slurmctld.pid ] && kill "$(cat /run/slurmctld.pid)" 2>/dev/null || true
  [ -f /run/munge/munged.pid ] && kill "$(cat /run/munge/munged.pid)" 2>/dev/null || true
  exit "$status"
}
trap cleanup EXIT

# munge: the key Debian's package made, the daemon as its own user.
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
[ -f /etc/munge/munge.key ] || { /usr/sbin/mungekey --create 2>/dev/null || dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 2>/dev/null; }
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
timeout 20 bash -c 'until munge -n </dev/null | unmunge >/dev/null 2>&1; do sleep 0.5; done'

# One node, localhost, no cgroups (works in containers).
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
cat > /etc/slurm/slurm.conf <<EOF
ClusterName=crumple-ci
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=60 State=UP
EOF
/usr/sbin/slurmctld -c
/usr/sbin/slurmd -N localhost
timeout 60 bash -c 'until sinfo -h -o %T 2>/dev/null | grep -qE "^(idle|mixed|allocated)"; do sleep 1; done' \
  || { sinfo -N -l || true; scontrol update nodename=localhost state=resume || true; sleep 2; }
sinfo

# The tiny study: 2 x 2 runs of a 295-bead sheet, one CPU each.
cat > "$work/study.toml" <<'EOF'
analyses = ["analyze", "ridges"]
[base.sheet]
r0 = 8.0
[base.material]
k_bend = 1000.0
[base.stop]
d1 = 0.15
[base.output]
thermo_every = 250
snapshot_every = 4000
snapshot_d1 = [0.05, 0.1, 0.15]
checkpoint_every = 2000
[axes]
"material.k_bend" = [1000.0, 100.0]
"dynamics.seed" = [1, 2]
[slurm]
cpus-per-task = 1
time = "00:10:00"
mem = "200M"
EOF
"$crumple" study "$work/study.toml" --out "$work/study" --slurm
grep -q -- '--array=0-3' "$work/study/slurm/array.sbatch"
"$work/study/slurm/submit.sh"
read -r array collect < "$work/study/slurm/jobs"

# Wait (at most 5 minutes) for the collection job to leave the queue.
timeout 300 bash -c "while squeue -h -j $array,$collect 2>/dev/null | grep -q .; do sleep 2; done" \
  || { echo "the Slurm jobs did not end within 5 minutes" >&2; squeue || true; exit 1; }

cat "$work/study/slurm/logs/collect.log"
python3 - "$work/study/study.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
runs = s["runs"]
bad = [r["name"] + ": " + r["status"] + " " + str(r.get("reason")) for r in runs if r["status"] != "finished"]
assert len(runs) == 4 and not bad, f"runs not finished: {bad}"
failed = [a["name"] + ": " + str(a.get("reason")) for a in s["analysis"] if a["status"] not in ("done", "up to date")]
assert s["analysis"] and not failed, f"analyses failed: {failed}"
print(f"slurm study: {len(runs)} runs finished, {len(s['analysis'])} analyses done")
EOF
test -s "$work/study/analysis/ridges/pooled.csv"
test -s "$work/study/analysis/fits.csv"
rm -rf "$work"
