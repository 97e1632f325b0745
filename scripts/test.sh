#!/usr/bin/env bash
# Run every dfav test: prepares the Rerun CLI venv the recording tests use, then the whole
# workspace's tests (unit, property and end-to-end over real processes and shared memory).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-venv.sh
export IOX2_LOG_LEVEL="${IOX2_LOG_LEVEL:-Error}"
cargo test --workspace --all-targets "$@"
