#!/usr/bin/env bash
# Fault benchmark (not a test): what a dead peer and a healthy long run cost in realtime.
#
#   scripts/fault-bench.sh [REPEATS] [HOVER_SECONDS]        (default 5 repeats, 60 s hovers)
#
# 1. Kill: REPEATS realtime runs of scenarios/hover-step.toml at 1 kHz with `--inject
#    kill:controller@4`; per run, the plant's wake-up jitter p99 over the 3 s before the kill and
#    over the steps after it (the failsafe flying, the plant never waiting for the dead
#    controller), their ratio, the steps that waited on the dead peer (report.json
#    timing.dead_peer_waits), and the landing (failures[].landed_t, the run's end).
# 2. Healthy hover: REPEATS realtime runs of HOVER_SECONDS with default options and every
#    process alive; per run, the failsafe steps (the watchdog must never trip), the longest
#    silence of the chain (consecutive steps without a Command) and the steps held.
# Prints one line per run and the medians. Release build; other load on the machine shows up
# in the numbers, so compare medians and ratios, never one run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
repeats="${1:-5}"
hover_secs="${2:-60}"
bin="${DFAV_BIN:-$root/target/release/dfav}"
if [ ! -x "$bin" ]; then
    echo "fault-bench: building the release binaries (a first build takes about 8 minutes)" >&2
    "$root/scripts/build.sh" mission
fi
out="${FAULT_BENCH_OUT:-$root/runs/fault-bench-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out"
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"

for i in $(seq 1 "$repeats"); do
    "$bin" run "$root/scenarios/hover-step.toml" --mode realtime --no-bridge --duration 12 \
        --inject kill:controller@4 --out "$out/kill-$i" >"$out/kill-$i.txt" 2>&1 || true
    "$bin" run "$root/scenarios/hover-step.toml" --mode realtime --no-bridge \
        --duration "$hover_secs" --out "$out/hover-$i" >"$out/hover-$i.txt" 2>&1 || true
done

python3 - "$out" "$repeats" <<'EOF'
import csv, json, statistics, sys
out, repeats = sys.argv[1], int(sys.argv[2])

def p99(xs):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(0.99 * len(xs)))] if xs else float("nan")

def med(xs):
    xs = [x for x in xs if x == x]
    return statistics.median(xs) if xs else float("nan")

print("kill:controller@4 (realtime, 1 kHz, hover-step):")
print(f"{'run':>4} {'p99 before us':>14} {'p99 after us':>13} {'ratio':>6} {'dead_peer_waits':>16} {'landed_t':>9} {'end_t':>7} {'exit reason'}")
ratios, befores, afters = [], [], []
for i in range(1, repeats + 1):
    d = f"{out}/kill-{i}"
    try:
        r = json.load(open(f"{d}/report.json"))
    except OSError:
        print(f"{i:>4} no report.json (see {d}.txt)")
        continue
    f = next((f for f in r["reliability"]["failures"] if f["process"] == "controller"), {})
    died = f.get("failsafe_t") or f.get("died_t") or 4.0
    before, after = [], []
    with open(f"{d}/timing.csv") as t:
        for row in csv.DictReader(t):
            if not row["jitter_us"]:
                continue
            ts, j = float(row["t"]), float(row["jitter_us"])
            if died - 3.0 <= ts < died:
                before.append(j)
            elif ts >= died:
                after.append(j)
    b, a = p99(before), p99(after)
    befores.append(b); afters.append(a); ratios.append(a / b if b > 0 else float("nan"))
    print(f"{i:>4} {b:>14.1f} {a:>13.1f} {ratios[-1]:>6.2f} {r['timing']['dead_peer_waits']:>16} "
          f"{(f.get('landed_t') or float('nan')):>9.3f} {r['sim_time_s']:>7.3f} {r['exit_reason']}")
print(f"median {med(befores):>11.1f} {med(afters):>13.1f} {med(ratios):>6.2f}")

print(f"\nhealthy hover (realtime, 1 kHz, default options):")
print(f"{'run':>4} {'steps':>7} {'failsafe steps':>15} {'longest silence ms':>19} {'held steps':>11} {'late steps':>11}")
fs, longest = [], []
for i in range(1, repeats + 1):
    d = f"{out}/hover-{i}"
    try:
        r = json.load(open(f"{d}/report.json"))
    except OSError:
        print(f"{i:>4} no report.json (see {d}.txt)")
        continue
    w = r["reliability"]["watchdog"]
    fs.append(r["reliability"]["failsafe"]["steps"]); longest.append(w["longest_silence_ms"])
    print(f"{i:>4} {r['steps']:>7} {fs[-1]:>15} {w['longest_silence_ms']:>19.1f} "
          f"{r['timing']['held_steps']:>11} {r['timing']['late_steps']:>11}")
print(f"total failsafe steps {sum(fs)}; longest silence: median {med(longest):.1f} ms, max {max(longest or [0]):.1f} ms")
EOF
echo "fault-bench: outputs in $out"
