#!/usr/bin/env bash
# Soak benchmark (not a test): one long realtime run at 1 kHz, the RSS of every process of the
# run (launcher with its recorder, plant, supervisor, controller, viewer-bridge) sampled from
# /proc each second, then the growth per process.
#
#   scripts/soak.sh [SECONDS] [OUT_DIR] [extra dfav run options...]    (default 600 s, runs/soak-*)
#
# Writes OUT_DIR/rss.csv (t_s,process,pid,rss_kib) and prints, per process: RSS after the 10 s
# warm-up, at the end, the maximum, and the growth rate (KiB/min) after the warm-up.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
secs="${1:-600}"
out="${2:-$root/runs/soak-$(date +%Y%m%d-%H%M%S)}"
shift $(( $# > 2 ? 2 : $# )) || true
bin="${DFAV_BIN:-$root/target/release/dfav}"
[ -x "$bin" ] || cargo build --quiet --release --workspace --manifest-path "$root/Cargo.toml"
run_id="soak$$"
mkdir -p "$out"

"$bin" run "$root/scenarios/hover-step.toml" --mode realtime --rate 1000 --duration "$secs" \
    --run-id "$run_id" --out "$out" "$@" >"$out/summary.txt" 2>"$out/stderr.txt" &
launcher=$!

rss_of() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || true; }
name_of() {
    local cmd; cmd="$(tr '\0' ' ' <"/proc/$1/cmdline" 2>/dev/null || true)"
    case "$cmd" in
        *dfav-plant*) echo plant ;; *dfav-supervisor*) echo supervisor ;;
        *dfav-controller*) echo controller ;; *dfav-viewer-bridge*) echo viewer-bridge ;;
        *) echo launcher ;;
    esac
}

echo "t_s,process,pid,rss_kib" >"$out/rss.csv"
t0=$(date +%s)
while kill -0 "$launcher" 2>/dev/null; do
    t=$(( $(date +%s) - t0 ))
    for pid in "$launcher" $(pgrep -P "$launcher" || true); do
        rss="$(rss_of "$pid")"
        [ -n "$rss" ] && echo "$t,$(name_of "$pid"),$pid,$rss" >>"$out/rss.csv"
    done
    sleep 1
done
wait "$launcher" || echo "soak: dfav run exited with $?" >&2

echo "soak: ${secs} s realtime at 1 kHz, samples in $out/rss.csv"
awk -F, 'NR > 1 {
    p = $2; t = $1; r = $4
    if (!(p in first) && t >= 10) { first[p] = r; t_first[p] = t }
    last[p] = r; t_last[p] = t
    if (r > max[p]) max[p] = r
} END {
    printf "%-14s %12s %12s %12s %14s\n", "process", "rss@10s KiB", "rss@end KiB", "max KiB", "growth KiB/min"
    for (p in last) {
        f = (p in first) ? first[p] : last[p]; tf = (p in first) ? t_first[p] : t_last[p]
        dt = t_last[p] - tf; rate = dt > 0 ? (last[p] - f) * 60 / dt : 0
        printf "%-14s %12d %12d %12d %14.1f\n", p, f, last[p], max[p], rate
    }
}' "$out/rss.csv"
grep -E "steps|latency" "$out/summary.txt" || true
