#!/usr/bin/env bash
# Sweep throughput and per-point start-up cost (docs/performance.md, "Sweeps"), for the
# sweep's two ways of running points: resident (the default: each worker's launcher, recorder and
# processes are started once and run point after point) and cold (`--no-prestart`: one
# `dfav run` per point, started at its turn):
#   - runs/s of a sweep of N identical TO1 hybrid runs (scenarios/to1-hybrid.toml) with
#     --jobs 1 and --jobs 2;
#   - the same for N one-step TO1 runs (duration=0.001: the run's start-up and end and one
#     step);
#   - start-up / TO1: the sweep's wall time per point with one-step runs against its wall time
#     per point with whole TO1 runs (what a point's start-up adds to the sweep), and, for the
#     cold runs, the same ratio of the median runs (the launcher's spawn to its exit); for the
#     resident runs, a point's median run is its hand-over to its reply.
# Each sweep is run R times, the configurations taking turns; the figures are the medians of the
# R repetitions. With DISK=1 also the cold runs with iceoryx2's default root /tmp/iceoryx2 (on
# this machine's disk) instead of the sweep's tmpfs root.
# Usage: scripts/sweep-bench.sh [N] [R]   (default N = 40, R = 3). DFAV_BIN: the dfav binary
# (default target/release/dfav).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
n=${1:-40}
reps=${2:-3}
bin=${DFAV_BIN:-$repo/target/release/dfav}
[ -x "$bin" ] || { echo "sweep-bench: no $bin (scripts/build.sh mission)" >&2; exit 1; }
export IOX2_LOG_LEVEL=Error
work=$(mktemp -d /tmp/dfav-sweep-bench.XXXXXX)
trap 'rm -rf "$work"' EXIT

# N identical points: a choice among one value draws the same point N times.
points() {
    printf 'scenario = "%s"\nset = [%s]\n[random]\nsamples = %s\n"initial.phi" = { dist = "choice", values = [0.25] }\n' \
        "$repo/scenarios/to1-hybrid.toml" "$1" "$n"
}
points '' >"$work/to1.toml"
points '"duration=0.001"' >"$work/one-step.toml"
printf '[global]\nroot-path = "/tmp/iceoryx2/"\nprefix = "iox2_"\n' >"$work/disk-root.toml"

field() { sed -nE "s/^ *\"$2\": ([0-9.e+-]+),?$/\1/p" "$1/summary.json"; }

# NAME SWEEP JOBS FLAG [env...]: every configuration the bench runs.
configs=(
    "res-to1-j1 to1 1 -"
    "res-to1-j2 to1 2 -"
    "res-one-j1 one-step 1 -"
    "res-one-j2 one-step 2 -"
    "cold-to1-j1 to1 1 --no-prestart"
    "cold-to1-j2 to1 2 --no-prestart"
    "cold-one-j1 one-step 1 --no-prestart"
    "cold-one-j2 one-step 2 --no-prestart"
)
if [ "${DISK:-0}" = 1 ]; then
    configs+=("disk-cold-to1-j1 to1 1 --no-prestart" "disk-cold-one-j1 one-step 1 --no-prestart")
fi

echo "sweep-bench: $n runs per sweep, $reps repetitions, $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq 1 "$reps"); do
    for c in "${configs[@]}"; do
        read -r name file jobs flag <<<"$c"
        out="$work/$name-$r"
        args=("$work/$file.toml" --out "$out" --jobs "$jobs")
        [ "$flag" = - ] || args+=("$flag")
        if [[ $name == disk-* ]]; then
            DFAV_IOX2_CONFIG="$work/disk-root.toml" "$bin" sweep "${args[@]}" 2>"$work/stderr"
        else
            "$bin" sweep "${args[@]}" 2>"$work/stderr"
        fi
        # The wait strategy the sweep chose (--jobs 1: busy-poll on a quiet machine).
        wait=$(sed -nE 's/.*every run with --wait ([a-z-]+).*/\1/p' "$work/stderr")
        echo "$name $(field "$out" wall_runs_per_s) $(field "$out" wall_run_time_s_median) $wait" >>"$work/figures"
        rm -rf "$out/points" "$out/runs"
    done
    echo "sweep-bench: repetition $r done, load average $(cut -d' ' -f1-3 /proc/loadavg)"
done

# The median of column COL (2: runs/s, 3: median run) of NAME's repetitions.
median() {
    awk -v name="$1" -v col="$2" '$1 == name { print $col }' "$work/figures" | sort -g |
        awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}
printf '%-18s %12s %14s %14s  %s\n' sweep "runs/s" "ms per point" "median run ms" "(runs/s and --wait of each repetition)"
for c in "${configs[@]}"; do
    read -r name _ <<<"$c"
    rate=$(median "$name" 2)
    printf '%-18s %12.2f %14.1f %14.1f  (%s)\n' "$name" "$rate" "$(awk -v r="$rate" 'BEGIN { print 1000 / r }')" \
        "$(awk -v m="$(median "$name" 3)" 'BEGIN { print 1000 * m }')" \
        "$(awk -v name="$name" '$1 == name { printf "%s%.2f %s", sep, $2, $4; sep = ", " }' "$work/figures")"
done
# Start-up / TO1: per point, one-step sweep against TO1 sweep (the medians' ratio).
per_point_ratio() {
    awk -v one="$(median "$1" 2)" -v to1="$(median "$2" 2)" 'BEGIN { printf "%.0f %%", 100 * to1 / one }'
}
run_ratio() {
    awk -v one="$(median "$1" 3)" -v to1="$(median "$2" 3)" 'BEGIN { printf "%.0f %%", 100 * one / to1 }'
}
echo "start-up / TO1, sweep wall time per point: resident --jobs 1 $(per_point_ratio res-one-j1 res-to1-j1), --jobs 2 $(per_point_ratio res-one-j2 res-to1-j2); cold --jobs 1 $(per_point_ratio cold-one-j1 cold-to1-j1), --jobs 2 $(per_point_ratio cold-one-j2 cold-to1-j2)"
echo "start-up / TO1, median runs (cold, --jobs 1): $(run_ratio cold-one-j1 cold-to1-j1)"
# A resident point's one-step run (hand-over to reply) against the TO1 sweep's wall time per
# point.
critical() {
    awk -v one="$(median "$1" 3)" -v to1="$(median "$2" 2)" 'BEGIN { printf "%.0f %%", 100 * one * to1 }'
}
echo "resident: one-step point (hand-over to reply) / TO1 wall time per point: --jobs 1 $(critical res-one-j1 res-to1-j1), --jobs 2 $(critical res-one-j2 res-to1-j2)"
if [ "${DISK:-0}" = 1 ]; then
    echo "disk root, cold --jobs 1: per point $(per_point_ratio disk-cold-one-j1 disk-cold-to1-j1), median runs $(run_ratio disk-cold-one-j1 disk-cold-to1-j1)"
fi
echo "sweep-bench: load average at the end $(cut -d' ' -f1-3 /proc/loadavg)"
