#!/usr/bin/env bash
# Run every dfav test: prepares the Rerun CLI venv the recording tests use, then the whole
# workspace's tests (unit, property and end-to-end over real processes and shared memory).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-venv.sh
# The workspace's debug build takes a few GB; a full disk makes the linker die with SIGBUS
# ("ld terminated with signal 7"), which says nothing about the cause. Say it up front.
free_kb=$(df -Pk . | awk 'NR==2 {print $4}')
if [ "${free_kb:-0}" -lt 4000000 ]; then
    echo "scripts/test.sh: only $((free_kb / 1024)) MB free on $(df -P . | awk 'NR==2 {print $6}'); the build needs about 4 GB" >&2
fi
# CI builds once from clean: incremental caches would only double the disk used.
if [ -n "${CI:-}" ]; then export CARGO_INCREMENTAL=0; fi
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
# The end-to-end tests start the process binaries of every crate (dfav-plant, dfav-controller, ...):
# `cargo test` alone builds only the binaries of the package under test, so build them all first.
cargo build --workspace --bins
cargo test --workspace --all-targets "$@"
