#!/usr/bin/env bash
# The one build of dfav: the release profile of Cargo.toml, which `./dfav` runs and
# scripts/test.sh tests (tests run on the same artifacts; nothing is compiled twice).
#
#   scripts/build.sh mission [CARGO ARGS]   the launcher and the mission's processes: dfav
#                                           (over its libraries dfav-run, dfav-recorder,
#                                           dfav-bench, dfav-sweep and dfav-plot),
#                                           dfav-plant, dfav-supervisor, dfav-controller,
#                                           dfav-viewer-bridge (what `./dfav run` needs)
#   scripts/build.sh gateway [CARGO ARGS]   the zenoh gateway, dfav-gateway (`--remote`,
#                                           `dfav attach`, `dfav bench --remote`), and the C
#                                           seat library libdfav_seat.so / .a (dfav-seat: its
#                                           zenoh seat is the gateway crate's client)
#
# The two are separate cargo invocations: the mission's build compiles none of zenoh's
# crates. Cargo unifies the features of shared dependencies over the packages one invocation
# selects, and zenoh asks for features of crates Rerun uses too (serde, bitflags, futures-util,
# tokio-util, ...): the two would compile each of those twice, with two feature sets, but for
# workspace-hack, a crate in both graphs whose dependencies ask each build for the union
# (scripts/workspace-hack.py keeps it complete). So the gateway's build reuses what the mission's
# built and compiles only zenoh's own crates and the gateway's.
# The mission build also makes dfav-linkem, scripts/netns.sh's link where the kernel has no netem.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
what="${1:-}"
shift || true
case "$what" in
    mission) packages=(-p dfav -p dfav-run -p dfav-recorder -p dfav-bench -p dfav-sweep -p dfav-plot -p plant -p supervisor -p controller -p viewer-bridge -p linkem) ;;
    gateway) packages=(-p gateway -p dfav-seat) ;;
    *)
        echo "usage: scripts/build.sh mission|gateway [CARGO ARGS]" >&2
        exit 2
        ;;
esac
exec cargo build --release --bins --lib --manifest-path "$root/Cargo.toml" "${packages[@]}" "$@"
