#!/usr/bin/env bash
# Two network namespaces joined by a link, for running the remote seat over a network that is
# not loopback (docs/remote.md, "Between two network namespaces"), with delay, jitter and loss
# on that link (tc netem, or dfav-linkem where the kernel has no netem).
#
#   scripts/netns.sh check [netem]      root, ip and tc there? (and the kernel's netem qdisc)
#   scripts/netns.sh up NAME [--net 10.X.Y] [--link veth|emulated|auto]
#                                       namespaces dfav-NAME-a and dfav-NAME-b, each with its
#                                       loopback up and one end of the link, `dfav0`, up:
#                                       10.X.Y.1/30 in a, 10.X.Y.2/30 in b (default X.Y from
#                                       NAME's checksum). The link (default veth):
#                                         veth      a veth pair; `netem` is tc netem on it
#                                         emulated  a TUN device in each namespace and
#                                                   dfav-linkem carrying the packets between
#                                                   them; `netem` restarts it with the figures
#                                         auto      veth if the kernel has netem, else emulated
#                                       prints "NS_A ADDR_A NS_B ADDR_B LINK"
#   scripts/netns.sh netem NAME DELAY [JITTER [LOSS]]
#                                       on both ends: each direction gets DELAY ± JITTER and
#                                       LOSS, so a round trip is 2 × DELAY; e.g.
#                                       `netem t1 1ms 0.2ms 1%` (units: us, ms; loss in %);
#                                       again to change it
#   scripts/netns.sh netem NAME off     no delay, no loss
#   scripts/netns.sh show NAME          the link, addresses and qdiscs of both ends
#   scripts/netns.sh exec NAME a|b CMD [ARGS...]
#                                       CMD inside namespace a or b (ip netns exec)
#   scripts/netns.sh down NAME          remove both namespaces (the link goes with them) and
#                                       stop the pair's dfav-linkem; a name that is not there
#                                       is no error
#   scripts/netns.sh list               the namespaces of this script (dfav-*-a, dfav-*-b)
#
# NAME: 1 to 32 characters of [A-Za-z0-9_]; the script adds the prefix "dfav-" and the suffixes
# "-a"/"-b", so two users (two tests) with different names never share a namespace. The devices
# are created directly inside their namespaces, so their name `dfav0` is the same in every pair
# and nothing is added to the root namespace. Neither namespace has a route but the /30 of the
# pair and its loopback: traffic cannot leave the two namespaces (so two pairs may even use the
# same addresses; distinct ones only make logs easier to read).
#
# Why netem on both ends: a qdisc shapes what leaves an interface. On a's end it delays a -> b
# (State and Mode, from the sim side in a), on b's end b -> a (Commands): both directions of
# the loop, as a real link would.
#
# iceoryx2 shared memory (/dev/shm, /tmp) is not in a network namespace: processes in a and b
# share it as any two processes do; only the network is separate.
#
# Exit status: 0 done; 2 bad usage; 3 something needed is missing (not root, no ip or tc, a
# kernel without the netem qdisc on a veth link, no dfav-linkem for an emulated one), with a
# message saying what.
set -euo pipefail

prog="scripts/netns.sh"
dev="dfav0"
root="$(cd "${0%/*}/.." && pwd)"
state="/run/dfav-netns"
linkem="${DFAV_LINKEM:-$root/target/release/dfav-linkem}"

die() {
    echo "$prog: $*" >&2
    exit "${status:-1}"
}
usage() {
    status=2 die "$*; usage: $prog check [netem] | up NAME [--net 10.X.Y] [--link veth|emulated|auto] | netem NAME DELAY [JITTER [LOSS]] | netem NAME off | show NAME | exec NAME a|b CMD... | down NAME | list"
}
missing() {
    status=3 die "$*"
}

need_tools() {
    local t
    for t in ip tc; do
        command -v "$t" >/dev/null 2>&1 ||
            missing "\`$t\` is not on PATH ($PATH): install iproute2 (Debian: apt-get install iproute2)"
    done
    [ "$EUID" -eq 0 ] ||
        missing "network namespaces need root (CAP_SYS_ADMIN, CAP_NET_ADMIN); this is uid $EUID"
}

# Why the kernel has no netem qdisc, as precisely as the machine tells.
netem_missing_reason() {
    local why="this kernel ($(uname -r)) has no netem qdisc: tc says \"Specified qdisc kind is unknown\""
    if [ -r /proc/config.gz ] && command -v zcat >/dev/null 2>&1; then
        local line
        line="$(zcat /proc/config.gz | grep -E '^(# )?CONFIG_NET_SCH_NETEM[ =]' || true)"
        [ -n "$line" ] && why="$why; /proc/config.gz: \"$line\""
    fi
    if [ ! -d "/lib/modules/$(uname -r)" ]; then
        why="$why; no /lib/modules/$(uname -r), so no sch_netem module can be loaded"
    fi
    echo "$why"
}

check_name() {
    [[ "${1:-}" =~ ^[A-Za-z0-9_]{1,32}$ ]] || usage "NAME must be 1 to 32 characters of [A-Za-z0-9_], not '${1:-}'"
}

ns_a() { echo "dfav-$1-a"; }
ns_b() { echo "dfav-$1-b"; }

exists() { ip netns list | awk '{print $1}' | grep -qx -- "$1"; }

# Does the kernel have the netem qdisc? Tried on the loopback of a throwaway namespace; the
# reason it has not, on stdout, when not.
netem_works() {
    local probe="dfav-probe$$-a" err ok=0
    ip netns add "$probe"
    if err="$(tc -n "$probe" qdisc add dev lo root netem delay 1ms 2>&1)"; then
        ok=1
    fi
    ip netns del "$probe"
    [ "$ok" -eq 1 ] && return 0
    case "$err" in
        *"qdisc kind is unknown"*) netem_missing_reason ;;
        *) echo "tc netem does not work here: $err" ;;
    esac
    return 1
}

cmd_check() {
    need_tools
    if [ "${1:-}" = netem ]; then
        local why
        why="$(netem_works)" || missing "$why (\`$prog up NAME --link emulated\` carries the link in userspace instead)"
        echo "$prog: root, ip, tc and the netem qdisc are there"
    else
        echo "$prog: root, ip and tc are there"
    fi
}

need_linkem() {
    [ -x "$linkem" ] || missing "no $linkem (DFAV_LINKEM): build it with scripts/build.sh mission"
}

# Start the pair's dfav-linkem with ARGS (after stopping the one running), in the background.
start_linkem() {
    local name="$1"
    shift
    stop_linkem "$name"
    mkdir -p "$state"
    setsid "$linkem" --a "$(ns_a "$name")" --b "$(ns_b "$name")" --dev "$dev" "$@" \
        </dev/null >>"$state/$name.log" 2>&1 &
    echo $! >"$state/$name.pid"
    # It attaches to both devices at once; the carrier comes up when it has.
    local i
    for i in $(seq 100); do
        if ip -n "$(ns_a "$name")" link show "$dev" | grep -q 'state UP' &&
            ip -n "$(ns_b "$name")" link show "$dev" | grep -q 'state UP'; then
            return 0
        fi
        kill -0 "$(cat "$state/$name.pid")" 2>/dev/null ||
            die "dfav-linkem ended: $(tail -n 3 "$state/$name.log")"
        sleep 0.02
    done
    die "the link of $name did not come up: $(tail -n 3 "$state/$name.log")"
}

# Stop the pair's dfav-linkem (by the pid this script recorded, if it is still that program).
stop_linkem() {
    local name="$1" pid
    [ -f "$state/$name.pid" ] || return 0
    pid="$(cat "$state/$name.pid")"
    if grep -qa dfav-linkem "/proc/$pid/cmdline" 2>/dev/null; then
        kill "$pid" 2>/dev/null || true
        local i
        for i in $(seq 100); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.01
        done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$state/$name.pid"
}

link_of() {
    cat "$state/$1.link" 2>/dev/null || echo veth
}

cmd_up() {
    local name="${1:-}" net="" link=veth
    check_name "$name"
    need_tools
    shift
    while [ $# -gt 0 ]; do
        case "$1" in
            --net)
                net="${2:-}"
                shift 2 || usage "--net needs 10.X.Y"
                ;;
            --link)
                link="${2:-}"
                shift 2 || usage "--link needs veth, emulated or auto"
                ;;
            *) usage "unknown argument '$1'" ;;
        esac
    done
    case "$link" in
        veth | emulated | auto) ;;
        *) usage "--link must be veth, emulated or auto, not '$link'" ;;
    esac
    if [ -z "$net" ]; then
        local sum
        sum="$(printf '%s' "$name" | cksum | awk '{print $1}')"
        net="10.$((200 + sum % 50)).$(((sum / 50) % 256))"
    fi
    [[ "$net" =~ ^10\.([0-9]{1,3})\.([0-9]{1,3})$ ]] &&
        [ "${BASH_REMATCH[1]}" -le 255 ] && [ "${BASH_REMATCH[2]}" -le 255 ] ||
        usage "--net must be 10.X.Y with X, Y in 0..255, not '$net'"
    if [ "$link" = auto ]; then
        if netem_works >/dev/null; then link=veth; else link=emulated; fi
    fi
    [ "$link" = emulated ] && need_linkem
    local a b
    a="$(ns_a "$name")"
    b="$(ns_b "$name")"
    exists "$a" && die "namespace $a exists already (another user of the name $name? \`$prog down $name\` removes it)"
    exists "$b" && die "namespace $b exists already (another user of the name $name? \`$prog down $name\` removes it)"
    # Whatever fails from here on, leave nothing behind.
    trap 'stop_linkem "$name"; ip netns del "$a" 2>/dev/null || true; ip netns del "$b" 2>/dev/null || true' ERR
    ip netns add "$a"
    ip netns add "$b"
    if [ "$link" = veth ]; then
        ip link add "$dev" netns "$a" type veth peer name "$dev" netns "$b"
    else
        ip -n "$a" tuntap add dev "$dev" mode tun
        ip -n "$b" tuntap add dev "$dev" mode tun
    fi
    ip -n "$a" addr add "$net.1/30" dev "$dev"
    ip -n "$b" addr add "$net.2/30" dev "$dev"
    local ns
    for ns in "$a" "$b"; do
        ip -n "$ns" link set lo up
        ip -n "$ns" link set "$dev" up
    done
    mkdir -p "$state"
    echo "$link" >"$state/$name.link"
    if [ "$link" = emulated ]; then
        start_linkem "$name"
    else
        local i
        for i in $(seq 100); do
            ip -n "$a" link show "$dev" | grep -q 'state UP' &&
                ip -n "$b" link show "$dev" | grep -q 'state UP' && break
            sleep 0.02
        done
    fi
    trap - ERR
    echo "$a $net.1 $b $net.2 $link"
}

cmd_down() {
    local name="${1:-}"
    check_name "$name"
    need_tools
    stop_linkem "$name"
    rm -f "$state/$name.link" "$state/$name.log"
    local ns
    for ns in "$(ns_a "$name")" "$(ns_b "$name")"; do
        if exists "$ns"; then
            ip netns del "$ns"
        fi
    done
}

# A tc time (500us, 0.5ms, 1ms, 1s) in microseconds, for dfav-linkem.
to_us() {
    awk -v t="$1" 'BEGIN {
        if (match(t, /^[0-9]*\.?[0-9]+(us|usec|ms|msec|s|sec)?$/) == 0) exit 1
        n = t + 0; u = t; sub(/^[0-9]*\.?[0-9]+/, "", u)
        if (u == "" || u == "us" || u == "usec") f = 1
        else if (u == "ms" || u == "msec") f = 1000
        else f = 1000000
        printf "%.3f\n", n * f }' || usage "not a time: '$1' (e.g. 250us, 1ms)"
}

cmd_netem() {
    local name="${1:-}"
    check_name "$name"
    shift
    [ $# -ge 1 ] || usage "netem needs DELAY (e.g. 1ms) or off"
    need_tools
    local a b
    a="$(ns_a "$name")"
    b="$(ns_b "$name")"
    exists "$a" && exists "$b" || die "no namespaces $a and $b: \`$prog up $name\` first"
    local delay="$1" jitter="${2:-}" loss="${3:-}" ns
    if [ "$(link_of "$name")" = emulated ]; then
        need_linkem
        if [ "$delay" = off ]; then
            start_linkem "$name"
            return
        fi
        local args=(--delay-us "$(to_us "$delay")")
        [ -n "$jitter" ] && args+=(--jitter-us "$(to_us "$jitter")")
        [ -n "$loss" ] && args+=(--loss "${loss%\%}")
        start_linkem "$name" "${args[@]}"
        return
    fi
    if [ "$delay" = off ]; then
        for ns in "$a" "$b"; do
            tc -n "$ns" qdisc del dev "$dev" root 2>/dev/null || true
        done
        return
    fi
    local args=(delay "$delay")
    [ -n "$jitter" ] && args+=("$jitter")
    [ -n "$loss" ] && args+=(loss "$loss")
    for ns in "$a" "$b"; do
        local err
        if ! err="$(tc -n "$ns" qdisc replace dev "$dev" root netem "${args[@]}" 2>&1)"; then
            case "$err" in
                *"qdisc kind is unknown"*) missing "$(netem_missing_reason) (\`$prog up $name --link emulated\` carries the link in userspace instead)" ;;
                *) die "tc -n $ns qdisc replace dev $dev root netem ${args[*]}: $err" ;;
            esac
        fi
    done
}

cmd_show() {
    local name="${1:-}"
    check_name "$name"
    need_tools
    echo "link: $(link_of "$name")"
    if [ -f "$state/$name.log" ]; then
        tail -n 1 "$state/$name.log"
    fi
    local ns
    for ns in "$(ns_a "$name")" "$(ns_b "$name")"; do
        echo "== $ns"
        ip -n "$ns" -brief addr show
        tc -n "$ns" qdisc show dev "$dev"
    done
}

cmd_exec() {
    local name="${1:-}" side="${2:-}" ns
    check_name "$name"
    case "$side" in
        a) ns="$(ns_a "$name")" ;;
        b) ns="$(ns_b "$name")" ;;
        *) usage "exec needs the side a or b, not '$side'" ;;
    esac
    shift 2
    [ $# -ge 1 ] || usage "exec needs a command"
    need_tools
    exec ip netns exec "$ns" "$@"
}

cmd_list() {
    need_tools
    ip netns list | awk '{print $1}' | grep -E '^dfav-[A-Za-z0-9_]+-[ab]$' || true
}

what="${1:-}"
shift || true
case "$what" in
    check) cmd_check "$@" ;;
    up) cmd_up "$@" ;;
    down) cmd_down "$@" ;;
    netem) cmd_netem "$@" ;;
    show) cmd_show "$@" ;;
    exec) cmd_exec "$@" ;;
    list) cmd_list ;;
    *) usage "unknown command '${what}'" ;;
esac
