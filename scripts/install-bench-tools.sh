#!/usr/bin/env bash
# Install the tools `dfav bench` and the profiling notes use: cyclictest (Debian package
# rt-tests), perf (linux-perf) and valgrind (callgrind). Whatever the distribution lacks is
# skipped with a message; dfav bench runs without them (cyclictest's columns are then empty).
set -uo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-bench-tools: no apt-get here; install rt-tests (cyclictest), perf and valgrind by hand" >&2
    exit 0
fi
$SUDO apt-get update -qq || echo "install-bench-tools: apt-get update failed, trying the cached lists" >&2
for pkg in rt-tests linux-perf valgrind; do
    if apt-cache show "$pkg" >/dev/null 2>&1; then
        DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$pkg" >/dev/null \
            && echo "install-bench-tools: $pkg installed" \
            || echo "install-bench-tools: $pkg could not be installed" >&2
    else
        echo "install-bench-tools: $pkg is not available from the configured repositories" >&2
    fi
done
command -v cyclictest >/dev/null && echo "cyclictest: $(command -v cyclictest)"
if command -v perf >/dev/null && perf stat -e instructions true >/dev/null 2>&1; then
    echo "perf: hardware counters available"
else
    echo "perf: not usable here (use valgrind --tool=callgrind on a lockstep run)"
fi
exit 0
