#!/usr/bin/env bash
# Run every dfav test: prepares the Rerun CLI venv the recording tests use, then the whole
# workspace's tests (unit, property and end-to-end over real processes and shared memory).
#
#   scripts/test.sh [TEST BINARY ARGS]   e.g. `scripts/test.sh watchdog::` (a filter) or
#                                        `scripts/test.sh --test-threads=1`, given to every test
#                                        binary
#
# One build: the tests run on the release artifacts `./dfav run` builds (scripts/build.sh), so
# after `./dfav run` only the test harnesses and the zenoh gateway are compiled. The order puts
# the gateway's build (a chain of zenoh's crates that mostly keeps one core busy) beside tests:
# the end-to-end harness first; the gateway in the background while the end-to-end tests that do
# not need it run; then the other harnesses in the background while the end-to-end tests that
# need the gateway (tests/e2e/gateway/) run; then the unit tests, the gateway's and pytest. The
# test binaries are run directly, not through `cargo test`, which would wait for the build
# directory a build beside it holds; each one in its package's folder, as cargo runs them. Every
# test binary runs even when one fails; the script fails if any did, and names them.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
work=$(mktemp -d -t dfav-test.XXXXXX)
gateway_pid=""
harnesses_pid=""
venv_pid=""
cleanup() {
    for pid in $gateway_pid $harnesses_pid $venv_pid; do
        pkill -P "$pid" 2>/dev/null || true
        kill "$pid" 2>/dev/null || true
    done
    rm -rf "$work"
}
trap cleanup EXIT

# The venv (pip downloads, mostly waiting on the network) is made while cargo builds; the tests
# that need it wait for it below.
scripts/setup-venv.sh >"$work/venv.log" 2>&1 &
venv_pid=$!
venv_ready() {
    if ! wait "$venv_pid"; then
        venv_pid=""
        cat "$work/venv.log" >&2
        echo "scripts/test.sh: scripts/setup-venv.sh failed (above): the recording and Python tests need .venv" >&2
        exit 1
    fi
    venv_pid=""
    cat "$work/venv.log"
}
# A full disk makes the linker die with SIGBUS ("ld terminated with signal 7"), which says
# nothing about the cause. Say it up front.
free_kb=$(df -Pk . | awk 'NR==2 {print $4}')
if [ "${free_kb:-0}" -lt 4000000 ]; then
    echo "scripts/test.sh: only $((free_kb / 1024)) MB free on $(df -P . | awk 'NR==2 {print $6}'); the build needs about 4 GB" >&2
fi
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"

# The test binaries of `cargo test ... --no-run` (its JSON messages on stdin), one per line:
# the package's folder, a tab, the executable.
test_binaries() {
    python3 -c '
import json, os, sys
for line in sys.stdin:
    try:
        m = json.loads(line)
    except ValueError:
        continue
    if m.get("reason") == "compiler-artifact" and m.get("profile", {}).get("test") and m.get("executable"):
        print(os.path.dirname(m["manifest_path"]) + "\t" + m["executable"])
'
}

failed_binaries=()
# Run every binary of the list file $1 with the arguments after it; an e2e binary also gets
# the extra arguments in E2E_ARGS (which part of it runs).
run_binaries() {
    local list=$1
    shift
    local dir exe extra
    while IFS=$'\t' read -r dir exe; do
        extra=()
        case "$(basename "$exe")" in
            e2e-*) extra=("${E2E_ARGS[@]}") ;;
        esac
        echo "     Running ${exe#"$root"/} ${extra[*]:-}"
        if ! (cd "$dir" && "$exe" "${extra[@]}" "$@"); then
            failed_binaries+=("${exe#"$root"/} ${extra[*]:-}")
        fi
    done <"$list"
}

# The end-to-end tests start the process binaries (dfav-plant, dfav-gateway, ...) from
# target/release, beside the dfav they run: the mission's build, with the end-to-end harness in
# the same invocation (on a fresh clone it compiles beside the build's last crates).
scripts/build.sh mission --test e2e --message-format=json-render-diagnostics | test_binaries >"$work/e2e-test"
if ! grep -q '/e2e-' "$work/e2e-test"; then
    echo "scripts/test.sh: no end-to-end test binary among the built tests (cargo's JSON not read?): nothing would be tested" >&2
    exit 1
fi

# The gateway and the C seat library in the background, a cargo invocation of its own
# (scripts/build.sh says why), while the end-to-end tests that do not need them run. Its output
# goes to a log, shown when it is done.
echo "scripts/test.sh: building the gateway (zenoh) in the background while the tests that do not need it run"
scripts/build.sh gateway >"$work/gateway.log" 2>&1 &
gateway_pid=$!

venv_ready
E2E_ARGS=(--skip gateway::)
run_binaries "$work/e2e-test" "$@"

gateway_built=1
if ! wait "$gateway_pid"; then
    gateway_built=0
fi
gateway_pid=""
echo "scripts/test.sh: the gateway's build:"
tail -n 3 "$work/gateway.log" || true
if [ "$gateway_built" -ne 1 ]; then
    cat "$work/gateway.log" >&2 || true
    echo "scripts/test.sh: the gateway did not build (above): the end-to-end tests over zenoh and the gateway's tests did not run" >&2
    failed_binaries+=("scripts/build.sh gateway")
fi

# The unit and integration test harnesses of every package, the gateway's last, in the
# background while the end-to-end tests over zenoh and with the C seat library run.
(
    cargo test --release --workspace --exclude gateway --exclude dfav-seat --all-targets --no-run \
        --message-format=json-render-diagnostics | test_binaries | grep -v '/e2e-' >"$work/mission-tests"
    if [ "$gateway_built" -eq 1 ]; then
        cargo test --release -p gateway -p dfav-seat --all-targets --no-run \
            --message-format=json-render-diagnostics | test_binaries >"$work/gateway-tests"
    fi
) >"$work/harnesses.log" 2>&1 &
harnesses_pid=$!

if [ "$gateway_built" -eq 1 ]; then
    E2E_ARGS=(gateway::)
    run_binaries "$work/e2e-test" "$@"
fi

if ! wait "$harnesses_pid"; then
    cat "$work/harnesses.log" >&2
    echo "scripts/test.sh: the test harnesses did not build (above)" >&2
    failed_binaries+=("the test harnesses (cargo test --no-run)")
fi
harnesses_pid=""
E2E_ARGS=()
if [ ! -s "$work/mission-tests" ]; then
    echo "scripts/test.sh: no unit test binary among the built tests (cargo's JSON not read?)" >&2
    failed_binaries+=("the unit tests (none found)")
fi
run_binaries "$work/mission-tests" "$@"
if [ "$gateway_built" -eq 1 ]; then
    if [ ! -s "$work/gateway-tests" ]; then
        echo "scripts/test.sh: the gateway's build gave no test binary (cargo's JSON not read?)" >&2
        failed_binaries+=("the gateway's tests (none found)")
    else
        run_binaries "$work/gateway-tests" "$@"
    fi
fi

# The Python package's tests (python/tests): its layouts against include/dfav.h, the seat logic,
# and its seats against real runs, local and over zenoh.
echo "     Running python/tests (pytest)"
.venv/bin/python -m pytest -q python/tests || failed_binaries+=("python/tests (pytest)")

if [ "${#failed_binaries[@]}" -ne 0 ]; then
    echo "scripts/test.sh: tests failed in:" >&2
    printf '  %s\n' "${failed_binaries[@]}" >&2
    exit 1
fi
echo "scripts/test.sh: every test passed"
