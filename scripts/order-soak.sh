#!/usr/bin/env bash
# Busy-poll order soak: N consecutive realtime busy-poll runs at each rate (default 20 at 1 kHz
# and 20 at 10 kHz) of hover-step.toml, with the placement `dfav run --rt` gives busy-poll (the
# loop on the last core, the launcher on core 0, mlockall, no SCHED_FIFO). Prints each run's
# busy-poll order figures from report.json (steps out of order, draws, the fallback's step,
# whether the run ended out of order) and fails if any run ended out of the loop's order.
#
#   scripts/order-soak.sh [RUNS] [SECONDS] [RATES]     e.g. scripts/order-soak.sh 20 2 1000,10000
#
# DFAV_BIN (default target/release/dfav) is the launcher; OUT_DIR (default a temporary folder)
# keeps the runs.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-20}"
seconds="${2:-2}"
rates="${3:-1000,10000}"
bin="${DFAV_BIN:-target/release/dfav}"
out="${OUT_DIR:-$(mktemp -d /tmp/dfav-order-soak.XXXXXX)}"
mkdir -p "$out"
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
if [ ! -x "$bin" ]; then
    echo "order-soak.sh: $bin not found (scripts/build.sh mission, or set DFAV_BIN)" >&2
    exit 2
fi
echo "order-soak.sh: $runs runs of ${seconds} s per rate ($rates), $bin, in $out; $(uptime)"
stuck=0
failed=0
for rate in ${rates//,/ }; do
    for i in $(seq 1 "$runs"); do
        dir="$out/$rate-$i"
        if ! "$bin" run scenarios/hover-step.toml --rt --wait busy-poll --rate "$rate" \
            --duration "$seconds" --no-bridge --out "$dir" >/dev/null 2>"$dir.err"; then
            echo "  $rate Hz run $i: dfav run failed (see $dir.err)"
            failed=$((failed + 1))
            continue
        fi
        line=$(python3 - "$dir/report.json" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
o = r["timing"]["busy_poll_order"]
t = r["timing"]
print(f'{o["steps_out_of_order"]} {o["redraws"]} {o["fallback_at_step"]} {o["out_of_order_at_end"]} '
      f'{r["steps"]} {t["deadline_misses"]} {t["latency_us"]["closed_loop"]["p50_us"]}')
EOF
)
        read -r wrong redraws fallback at_end steps misses p50 <<<"$line"
        echo "  $rate Hz run $i: steps $steps, out of order $wrong, draws $redraws, fallback at step $fallback, out of order at the end $at_end, misses $misses, loop p50 $p50 us"
        if [ "$at_end" = "True" ]; then stuck=$((stuck + 1)); fi
    done
done
echo "order-soak.sh: $stuck run(s) ended out of order, $failed run(s) failed"
[ "$stuck" -eq 0 ] && [ "$failed" -eq 0 ]
