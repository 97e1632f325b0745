#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, to check dfav's Slurm scripts end to end:
# installs Debian's slurm-wlm and munge (apt-get, as root) if missing, starts munged, slurmctld
# and slurmd with a generated slurm.conf (everything under $STATE), runs a small sweep as a
# two-task array job (scripts/slurm/sweep-array.sbatch) and the dependent merge job
# (scripts/slurm/sweep-merge.sbatch), runs the same sweep locally, and compares the two
# results.csv without their wall_ columns. Exits non-zero if they differ or anything fails.
#
# DFAV_BIN: the dfav binary (default target/release/dfav; its process
# binaries beside it). STATE: where the cluster's files go (default /tmp/dfav-slurm-local).
# The daemons this script starts are stopped when it ends.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
say() { echo "slurm-local: $*" >&2; }
die() { say "$*"; exit 1; }

if [ -z "${DFAV_BIN:-}" ]; then
    DFAV_BIN=$repo/target/release/dfav
fi
DFAV_BIN=$(cd "$(dirname "$DFAV_BIN")" && pwd)/$(basename "$DFAV_BIN")
[ -x "$DFAV_BIN" ] || die "no dfav binary at $DFAV_BIN (scripts/build.sh mission, or set DFAV_BIN)"
export DFAV_BIN IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
[ "$(id -u)" = 0 ] || die "run as root: it installs packages and starts slurmctld, slurmd and munged"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q slurm-wlm munge >/dev/null
fi

STATE=${STATE:-/tmp/dfav-slurm-local}
rm -rf "$STATE"
mkdir -p "$STATE"/{ctld,spool,work}
host=$(hostname -s)
cpus=$(nproc)
cleanup() {
    for pidfile in "$STATE/slurmd.pid" "$STATE/slurmctld.pid" "$STATE/munge/munged.pid"; do
        if [ -s "$pidfile" ]; then kill "$(cat "$pidfile")" 2>/dev/null || true; fi
    done
}
trap cleanup EXIT

# munge: a key of its own for this cluster, a daemon with its socket under $STATE.
mkdir -p "$STATE/munge"
chown munge: "$STATE/munge" 2>/dev/null || true
chmod 0700 "$STATE/munge"
dd if=/dev/urandom of="$STATE/munge/munge.key" bs=1024 count=1 status=none
chown munge: "$STATE/munge/munge.key" 2>/dev/null || true
chmod 0400 "$STATE/munge/munge.key"
socket=$STATE/munge/munge.socket
runuser -u munge -- munged --key-file="$STATE/munge/munge.key" --socket="$socket" \
    --pid-file="$STATE/munge/munged.pid" --log-file="$STATE/munge/munged.log" \
    --seed-file="$STATE/munge/munged.seed" --force

cat >"$STATE/slurm.conf" <<EOF
ClusterName=dfavlocal
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdTimeout=60
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
export SLURM_CONF=$STATE/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 1 60); do
    if sinfo -h -N -o '%t' 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; then break; fi
    sleep 1
done
sinfo -h -N -o '%t' | grep -Eq '^(idle|mix|alloc)' || {
    tail -20 "$STATE/slurmctld.log" "$STATE/slurmd.log" >&2 || true
    die "the node did not come up (logs above)"
}
say "cluster up: node $host, $cpus CPU(s), SLURM_CONF=$SLURM_CONF"

# A small sweep: TO1 hybrid at 200 Hz over the initial tilt and the motor time constant.
sweep=$STATE/work/small.toml
cat >"$sweep" <<EOF
scenario = "$repo/scenarios/to1-hybrid.toml"
set = ["duration=1.5", "sim.rate=200.0"]
[grid]
"initial.phi" = [0.2, 0.25]
"motor.tau_up" = [0.1, 0.2, 0.3]
EOF
root=$STATE/work/cluster
out=$(scripts/slurm/submit.sh "$sweep" "$root" 2)
say "$out"
merge_id=$(echo "$out" | sed -E 's/.*merge job ([0-9]+).*/\1/')
for _ in $(seq 1 600); do
    if ! squeue -h -j "$merge_id" 2>/dev/null | grep -q .; then break; fi
    sleep 1
done
state=$(sacct -n -X -j "$merge_id" -o State 2>/dev/null | head -1 | tr -d ' ' || true)
[ -f "$root/merged/results.csv" ] || {
    cat "$root"/*.out >&2 2>/dev/null || true
    die "the merge job ($merge_id${state:+, $state}) wrote no results.csv (job output above)"
}
say "cluster sweep merged: $root/merged/results.csv"

local_out=$STATE/work/local
"$DFAV_BIN" sweep "$sweep" --out "$local_out" --jobs "$cpus"

# The wall_ columns (wall time, host, pid) are the last three of results.csv.
strip() { sed -E 's/,[^,]*,[^,]*,[^,]*$//' "$1"; }
if diff <(strip "$root/merged/results.csv") <(strip "$local_out/results.csv") >"$STATE/work/diff.txt"; then
    rows=$(($(wc -l <"$local_out/results.csv") - 1))
    say "OK: the two-task array job's merged results.csv equals the local sweep's ($rows rows, wall_ columns aside)"
else
    cat "$STATE/work/diff.txt" >&2
    die "FAILED: the cluster's results differ from the local sweep's (diff above)"
fi
