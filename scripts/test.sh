#!/usr/bin/env bash
# Run every dfav test: prepares the Rerun CLI venv the recording tests use, then the whole
# workspace's tests (unit, property and end-to-end over real processes and shared memory).
#
# One build: the tests run on the release artifacts `./dfav run` builds (scripts/build.sh), so
# after `./dfav run` only the test harnesses and the zenoh gateway are compiled. Every test
# binary runs even when one fails (--no-fail-fast); the script fails if any did.
set -euo pipefail
cd "$(dirname "$0")/.."
# The venv (pip downloads, mostly waiting on the network) is made while cargo builds; the tests
# that need it wait for it below.
venv_log=$(mktemp -t dfav-setup-venv.XXXXXX)
scripts/setup-venv.sh >"$venv_log" 2>&1 &
venv_pid=$!
venv_ready() {
    if ! wait "$venv_pid"; then
        cat "$venv_log" >&2
        echo "scripts/test.sh: scripts/setup-venv.sh failed (above): the recording and Python tests need .venv" >&2
        exit 1
    fi
    cat "$venv_log"
    rm -f "$venv_log"
}
# A full disk makes the linker die with SIGBUS ("ld terminated with signal 7"), which says
# nothing about the cause. Say it up front.
free_kb=$(df -Pk . | awk 'NR==2 {print $4}')
if [ "${free_kb:-0}" -lt 4000000 ]; then
    echo "scripts/test.sh: only $((free_kb / 1024)) MB free on $(df -P . | awk 'NR==2 {print $6}'); the build needs about 4 GB" >&2
fi
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
# The end-to-end tests start the process binaries (dfav-plant, dfav-gateway, ...) from
# target/release, beside the dfav they run: build them all first. The gateway has a cargo
# invocation of its own, and so have its tests and those of the C seat library, which depends
# on it (scripts/build.sh says why).
scripts/build.sh mission
scripts/build.sh gateway
venv_ready
failed=0
cargo test --release --workspace --exclude gateway --exclude dfav-seat --all-targets --no-fail-fast "$@" || failed=1
cargo test --release -p gateway -p dfav-seat --all-targets --no-fail-fast "$@" || failed=1
# The Python package's tests (python/tests): its layouts against include/dfav.h, the seat logic,
# and its seats against real runs, local and over zenoh.
.venv/bin/python -m pytest -q python/tests || failed=1
if [ "$failed" -ne 0 ]; then
    echo "scripts/test.sh: some tests failed (see above)" >&2
fi
exit "$failed"
