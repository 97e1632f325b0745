#!/usr/bin/env bash
# Create (or reuse) the Python venv of the tests: the Rerun CLI (.venv/bin/rerun), the dfav
# package of python/ (the controller and supervisor seats, the log reader) with iceoryx2's and
# zenoh's bindings, and pytest for the package's tests.
# Idempotent: does nothing when the right versions are already installed.
set -euo pipefail
cd "$(dirname "$0")/.."
RERUN_VERSION=0.36.3
# iceoryx2's and zenoh's Python bindings, which python/pyproject.toml pins too.
ICEORYX2_VERSION=0.10.0
ZENOH_VERSION=1.10.2
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
if ! .venv/bin/python -c "import rerun, sys; sys.exit(rerun.__version__ != '$RERUN_VERSION')" 2>/dev/null; then
    .venv/bin/python -m pip install --quiet "rerun-sdk==$RERUN_VERSION"
fi
if ! .venv/bin/python -c "import importlib.metadata as m, sys; sys.exit(m.version('iceoryx2') != '$ICEORYX2_VERSION')" 2>/dev/null; then
    .venv/bin/python -m pip install --quiet "iceoryx2==$ICEORYX2_VERSION"
fi
if ! .venv/bin/python -c "import importlib.metadata as m, sys; sys.exit(m.version('eclipse-zenoh') != '$ZENOH_VERSION')" 2>/dev/null; then
    .venv/bin/python -m pip install --quiet "eclipse-zenoh==$ZENOH_VERSION"
fi
# The Python package's own tests (python/tests, run by scripts/test.sh).
PYTEST_VERSION=8.3.4
PYTEST_TIMEOUT_VERSION=2.3.1
if ! .venv/bin/python -c "import importlib.metadata as m, sys; sys.exit(m.version('pytest') != '$PYTEST_VERSION' or m.version('pytest-timeout') != '$PYTEST_TIMEOUT_VERSION')" 2>/dev/null; then
    .venv/bin/python -m pip install --quiet "pytest==$PYTEST_VERSION" "pytest-timeout==$PYTEST_TIMEOUT_VERSION"
fi
# The dfav package: reinstalled when python/ changed since the last install (its files' hash).
dfav_hash=$( (echo python/pyproject.toml; find python/dfav -name '*.py') | LC_ALL=C sort | xargs cat | sha256sum | cut -d' ' -f1)
if [ "$(cat .venv/.dfav-python-hash 2>/dev/null)" != "$dfav_hash" ] || ! .venv/bin/python -c "import dfav" 2>/dev/null; then
    .venv/bin/python -m pip install --quiet --no-deps --force-reinstall ./python
    echo "$dfav_hash" > .venv/.dfav-python-hash
fi
.venv/bin/rerun analytics disable >/dev/null 2>&1 || true
echo "rerun $(.venv/bin/python -c 'import rerun; print(rerun.__version__)'), dfav $(.venv/bin/python -c 'import importlib.metadata as m; print(m.version("dfav"))') in $(pwd)/.venv"
