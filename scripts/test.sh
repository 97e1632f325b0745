#!/usr/bin/env bash
# Run every dfav test: prepares the Rerun CLI venv the recording tests use, then the whole
# workspace's tests (unit, property and end-to-end over real processes and shared memory).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-venv.sh
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
# The end-to-end tests start the process binaries of every crate (dfav-plant, dfav-controller, ...):
# `cargo test` alone builds only the binaries of the package under test, so build them all first.
cargo build --workspace --bins
cargo test --workspace --all-targets "$@"
