#!/usr/bin/env bash
# One shard of a dfav sweep per array task: task I of an array of N runs the points with
# index mod N = I into ROOT/shard-I. Submit with scripts/slurm/submit.sh, or by hand:
#   sbatch --array=0-3 scripts/slurm/sweep-array.sbatch SWEEP.toml ROOT
# DFAV_BIN names the dfav binary (default: dfav on PATH). A requeued or resubmitted task
# continues its shard (--resume): finished points are not run again.
#SBATCH --job-name=dfav-sweep
#SBATCH --output=dfav-sweep-%A_%a.out
#SBATCH --cpus-per-task=1
set -euo pipefail
sweep=${1:?usage: sweep-array.sbatch SWEEP.toml ROOT}
root=${2:?usage: sweep-array.sbatch SWEEP.toml ROOT}
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-(N-1)}"
if [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ]; then
    echo "sweep-array.sbatch: the array must start at 0 (--array=0-(N-1)), not ${SLURM_ARRAY_TASK_MIN}" >&2
    exit 2
fi
n=$((SLURM_ARRAY_TASK_MAX + 1))
i=$SLURM_ARRAY_TASK_ID
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
# No --jobs: the sweep chooses it from the CPUs the task may use (its affinity mask), as it
# places busy-polling runs on them (docs/sweeps.md, "What a point is").
exec "${DFAV_BIN:-dfav}" sweep "$sweep" --out "$root/shard-$i" --shard "$i/$n" --resume
