#!/usr/bin/env bash
# Create (or reuse) the Python venv with the Rerun CLI used by the tests: .venv/bin/rerun.
# Idempotent: does nothing when the right rerun-sdk is already installed.
set -euo pipefail
cd "$(dirname "$0")/.."
RERUN_VERSION=0.36.3
# iceoryx2's Python binding, for the test of a third-party subscriber (tools/read_state.py).
ICEORYX2_VERSION=0.10.0
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
if ! .venv/bin/python -c "import rerun, sys; sys.exit(rerun.__version__ != '$RERUN_VERSION')" 2>/dev/null; then
    .venv/bin/pip install --quiet "rerun-sdk==$RERUN_VERSION"
fi
if ! .venv/bin/python -c "import importlib.metadata as m, sys; sys.exit(m.version('iceoryx2') != '$ICEORYX2_VERSION')" 2>/dev/null; then
    .venv/bin/pip install --quiet "iceoryx2==$ICEORYX2_VERSION"
fi
.venv/bin/rerun analytics disable >/dev/null 2>&1 || true
echo "rerun $(.venv/bin/python -c 'import rerun; print(rerun.__version__)') in $(pwd)/.venv"
