#!/usr/bin/env bash
# Soak benchmark (not a test): one long run of hover-step.toml at 1 kHz with the viewer-bridge
# saving every step, the RSS of every process of the run (launcher with its recorder, plant,
# supervisor, controller, viewer-bridge) sampled from /proc each second, then each process's RSS
# slope.
#
#   scripts/soak.sh [--mode realtime|lockstep] [SECONDS] [OUT_DIR] [extra dfav run options...]
#   (default: realtime, 600 s, runs/soak-*)
#
# realtime: the slope is over wall time (MiB per wall minute). lockstep: the chain runs as fast
# as it can with no backlog (the plant waits for the recorder and the saving bridge), and the
# slope is over simulated time (the recorder's progress, the last step in trace.csv): MiB per
# simulated minute, which at 1 kHz is the growth per 60 000 steps, i.e. MiB/min of a 1 kHz
# realtime run without its load effects. SECONDS is simulated time in both modes.
#
# Environment: WARMUP (seconds, wall or simulated as the slope, left out of the slope; default
# 60), DFAV_BIN (default target/release/dfav, built when missing), RERUN (the Rerun CLI for
# `rerun rrd verify`, default .venv/bin/rerun from scripts/setup-venv.sh; skipped with a note
# when absent).
#
# Writes OUT_DIR/rss.csv (t_s,sim_s,process,pid,rss_kib; sim_s: the recorder's progress, empty
# before the first trace row) and prints, per process: the RSS at the end of the warm-up, at the
# end, the maximum, and the least-squares slope (MiB/min) of RSS for the samples after the
# warm-up; then the load average and the `rerun rrd verify` result of every .rrd segment.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
mode=realtime
if [ "${1:-}" = "--mode" ]; then
    mode="${2:?--mode needs realtime or lockstep}"
    shift 2
fi
case "$mode" in
    realtime | lockstep) ;;
    *) echo "soak: --mode $mode: expected realtime or lockstep" >&2; exit 2 ;;
esac
secs="${1:-600}"
out="${2:-$root/runs/soak-$(date +%Y%m%d-%H%M%S)}"
shift $(( $# > 2 ? 2 : $# )) || true
warmup="${WARMUP:-60}"
bin="${DFAV_BIN:-$root/target/release/dfav}"
rerun="${RERUN:-$root/.venv/bin/rerun}"
[ -x "$bin" ] || "$root/scripts/build.sh" mission --quiet
run_id="soak$$"
mkdir -p "$out"

export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
"$bin" run "$root/scenarios/hover-step.toml" --mode "$mode" --rate 1000 --duration "$secs" \
    --run-id "$run_id" --out "$out" "$@" >"$out/summary.txt" 2>"$out/stderr.txt" &
launcher=$!

rss_of() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || true; }
name_of() {
    local cmd; cmd="$(tr '\0' ' ' <"/proc/$1/cmdline" 2>/dev/null || true)"
    case "$cmd" in
        *dfav-plant*) echo plant ;; *dfav-supervisor*) echo supervisor ;;
        *dfav-controller*) echo controller ;; *dfav-viewer-bridge*) echo viewer-bridge ;;
        *dfav-*) echo other ;; *) echo launcher ;;
    esac
}
# Simulated time of the last whole row of trace.csv (its first column), read from the file's end.
sim_of() {
    { tail -c 2048 "$out/trace.csv" 2>/dev/null || true; } |
        awk -F, 'NR > 1 && $1 ~ /^[0-9.]+$/ && NF > 30 {t = $1} END {print t}'
}

echo "t_s,sim_s,process,pid,rss_kib" >"$out/rss.csv"
t0=$(date +%s)
while kill -0 "$launcher" 2>/dev/null; do
    t=$(( $(date +%s) - t0 ))
    sim="$(sim_of)"
    for pid in "$launcher" $(pgrep -P "$launcher" || true); do
        rss="$(rss_of "$pid")"
        [ -n "$rss" ] && echo "$t,$sim,$(name_of "$pid"),$pid,$rss" >>"$out/rss.csv"
    done
    sleep 1
done
status=0
wait "$launcher" || status=$?
[ "$status" -eq 0 ] || echo "soak: dfav run exited with $status (see $out/stderr.txt)" >&2

axis=$([ "$mode" = lockstep ] && echo "simulated" || echo "wall")
echo "soak: ${secs} s $mode at 1 kHz ($(basename "$(dirname "$bin")") build), bridge saving every step;" \
    "warm-up ${warmup} s; slope over $axis time; $(($(date +%s) - t0)) s wall; samples in $out/rss.csv"
awk -F, -v warmup="$warmup" -v mode="$mode" 'NR > 1 {
    p = $3; t = (mode == "lockstep") ? $2 : $1; r = $5 / 1024.0
    if (t == "" || t < warmup) next
    if (!(p in n)) first[p] = r
    n[p]++; st[p] += t; sr[p] += r; stt[p] += t * t; str[p] += t * r
    last[p] = r
    if (r > max[p]) max[p] = r
} END {
    printf "%-14s %8s %14s %12s %10s %14s\n", "process", "samples", "rss@warmup MiB", "rss@end MiB", "max MiB", "slope MiB/min"
    for (p in n) {
        d = n[p] * stt[p] - st[p] * st[p]
        slope = d > 0 ? (n[p] * str[p] - st[p] * sr[p]) / d * 60 : 0
        printf "%-14s %8d %14.1f %12.1f %10.1f %14.3f\n", p, n[p], first[p], last[p], max[p], slope
    }
}' "$out/rss.csv" | sort
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
grep -E "steps|latency|drops" "$out/summary.txt" || true
# Every process was alive the whole run: the watchdog must not have flown a single failsafe step.
if [ -f "$out/report.json" ]; then
    python3 - "$out/report.json" <<'EOF_PY' || status=1
import json, sys
r = json.load(open(sys.argv[1]))
w, f = r["reliability"]["watchdog"], r["reliability"]["failsafe"]
print(f"watchdog: failsafe steps {f['steps']} (hold {w['hold_ms']} ms, failsafe {w['failsafe_ms']} ms); "
      f"longest silence {w['longest_silence_ms']:.1f} ms; silences past the hold {w['silences']}; "
      f"held steps {r['timing']['held_steps']}; dead_peer_waits {r['timing']['dead_peer_waits']}")
sys.exit(1 if f["steps"] else 0)
EOF_PY
fi
shopt -s nullglob
segments=("$out"/*.rrd)
if [ "${#segments[@]}" -eq 0 ]; then
    echo "soak: no .rrd in $out" >&2
    status=1
elif [ -x "$rerun" ]; then
    for f in "${segments[@]}"; do
        if v="$("$rerun" rrd verify "$f" 2>&1)"; then
            echo "rrd verify $(basename "$f") ($(du -m "$f" | cut -f1) MiB): ok: ${v##*$'\n'}"
        else
            echo "rrd verify $(basename "$f"): FAILED: $v"
            status=1
        fi
    done
else
    echo "soak: no Rerun CLI at $rerun (scripts/setup-venv.sh): rrd verify skipped" >&2
fi
exit "$status"
