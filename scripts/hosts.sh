#!/usr/bin/env bash
# Emulated hosts on this machine: K network namespaces on one private bridge, to try the
# multi-machine deployment (docs/multi_host.md) without several machines.
#
# Usage: scripts/hosts.sh up K [--rate RATE] [--burst B] [--latency L]
#        scripts/hosts.sh rate RATE|none [--burst B] [--latency L]
#        scripts/hosts.sh exec HOST CMD [ARGS...]
#        scripts/hosts.sh list
#        scripts/hosts.sh down
#   up K         make hosts 1..K (K from 1 to 250): namespace <prefix>h<i> with interface eth0 at
#                <subnet>.<i>/24, its veth peer h<i> in the bridge namespace <prefix>br, attached
#                to bridge br0; lo up everywhere;
#                no route but the /24 (no default route): nothing can leave the namespaces
#   --rate RATE  limit each host's link with tc tbf (e.g. 250kbit), both directions: the host's
#                eth0 egress and the bridge-side h<i> egress
#   --burst B    tbf burst (default 32kbit); --latency L: tbf latency (default 400ms)
#   rate         change (or remove, with `none`) the limit of every host that is up
#   exec         run CMD inside host HOST's namespace (HOST: 3, h3 or <prefix>h3) with this
#                environment, as `ip netns exec`
#   list         the namespaces of this prefix with their addresses and qdiscs
#   down         stop what still runs inside them and delete every namespace of this prefix
#                (and with it every veth and the bridge); safe to repeat
#   -h, --help   this help
#
# Environment: CPF_HOSTS_PREFIX (default "cpf") names the namespaces, so that two runs do not
# collide; CPF_HOSTS_SUBNET (default 10.231.0) the first three octets of the addresses, which
# exist only inside the namespaces. Needs root and iproute2 (ip, tc).
# Exit code: 0 on success, 1 on failure, 2 for bad usage.
set -uo pipefail

usage() { sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//'; }
die() { printf 'hosts.sh: %s\n' "$*" >&2; exit 1; }
bad() { printf 'hosts.sh: %s (see --help)\n' "$*" >&2; exit 2; }

PREFIX="${CPF_HOSTS_PREFIX:-cpf}"
SUBNET="${CPF_HOSTS_SUBNET:-10.231.0}"
BR_NS="${PREFIX}br"

[[ $# -ge 1 ]] || { usage >&2; exit 2; }
case "$1" in -h|--help|help) usage; exit 0 ;; esac

[[ "$PREFIX" =~ ^[A-Za-z0-9_-]{1,40}$ ]] || bad "CPF_HOSTS_PREFIX must be 1-40 characters of [A-Za-z0-9_-], got '$PREFIX'"
[[ "$SUBNET" =~ ^[0-9]{1,3}\.[0-9]{1,3}\.[0-9]{1,3}$ ]] || bad "CPF_HOSTS_SUBNET must be three octets like 10.231.0, got '$SUBNET'"

need_tools() {
    command -v ip >/dev/null 2>&1 || die "the 'ip' command (iproute2) is missing: apt-get install iproute2"
    [[ "$(id -u)" -eq 0 ]] || die "network namespaces need root (run as root or with sudo)"
}
need_tc() { command -v tc >/dev/null 2>&1 || die "the 'tc' command (iproute2) is missing: apt-get install iproute2"; }

# The host namespaces of this prefix, sorted by number.
host_namespaces() {
    ip netns list 2>/dev/null | awk '{print $1}' | grep -E "^${PREFIX}h[0-9]+$" | sort -V
}
ns_exists() { ip netns list 2>/dev/null | awk '{print $1}' | grep -qx "$1"; }

host_ns() {  # HOST -> namespace name
    local h="$1"
    case "$h" in
        "$PREFIX"h[0-9]*) ;;
        h[0-9]*) h="${PREFIX}$h" ;;
        [0-9]*) h="${PREFIX}h$h" ;;
        *) bad "host '$1' is none of N, hN, ${PREFIX}hN" ;;
    esac
    [[ "$h" =~ ^${PREFIX}h[0-9]+$ ]] || bad "host '$1' is none of N, hN, ${PREFIX}hN"
    ns_exists "$h" || die "no host namespace '$h' (is 'hosts.sh up' done with CPF_HOSTS_PREFIX=$PREFIX?)"
    echo "$h"
}

RATE="" BURST="32kbit" LATENCY="400ms"
parse_tbf() {  # the --rate/--burst/--latency options; leaves the rest in REST
    REST=()
    while [[ $# -gt 0 ]]; do
        case "$1" in
            --rate) [[ $# -ge 2 ]] || bad "--rate needs a rate like 250kbit"; RATE="$2"; shift 2 ;;
            --burst) [[ $# -ge 2 ]] || bad "--burst needs a size like 32kbit"; BURST="$2"; shift 2 ;;
            --latency) [[ $# -ge 2 ]] || bad "--latency needs a time like 400ms"; LATENCY="$2"; shift 2 ;;
            *) REST+=("$1"); shift ;;
        esac
    done
}

apply_rate() {  # i RATE|none
    local i="$1" rate="$2" ns="${PREFIX}h$1"
    ip -n "$ns" link show eth0 >/dev/null 2>&1 || { echo "hosts.sh: host $i has no eth0 in $ns" >&2; return 1; }
    tc -n "$ns" qdisc del dev eth0 root 2>/dev/null || true
    tc -n "$BR_NS" qdisc del dev "h$i" root 2>/dev/null || true
    [[ "$rate" == none ]] && return 0
    tc -n "$ns" qdisc add dev eth0 root tbf rate "$rate" burst "$BURST" latency "$LATENCY" || {
        echo "hosts.sh: tc tbf on $ns/eth0 failed (rate '$rate', burst '$BURST', latency '$LATENCY')" >&2
        return 1
    }
    tc -n "$BR_NS" qdisc add dev "h$i" root tbf rate "$rate" burst "$BURST" latency "$LATENCY" || {
        echo "hosts.sh: tc tbf on $BR_NS/h$i failed" >&2
        return 1
    }
}

cmd_down() {
    local ns pids left=()
    for ns in $(host_namespaces) $(ns_exists "$BR_NS" && echo "$BR_NS"); do
        pids="$(ip netns pids "$ns" 2>/dev/null | tr '\n' ' ')"
        if [[ -n "${pids// /}" ]]; then
            echo "hosts.sh: stopping what still runs in $ns: $pids" >&2
            # shellcheck disable=SC2086
            kill -TERM $pids 2>/dev/null
            left+=("$ns")
        fi
    done
    if [[ ${#left[@]} -gt 0 ]]; then
        local k
        for ((k = 0; k < 50; k++)); do
            pids=""
            for ns in "${left[@]}"; do pids+="$(ip netns pids "$ns" 2>/dev/null | tr '\n' ' ')"; done
            [[ -z "${pids// /}" ]] && break
            sleep 0.1
        done
        # shellcheck disable=SC2086
        [[ -n "${pids// /}" ]] && kill -KILL $pids 2>/dev/null
    fi
    local rc=0
    for ns in $(host_namespaces) $(ns_exists "$BR_NS" && echo "$BR_NS"); do
        ip netns del "$ns" || { echo "hosts.sh: could not delete namespace $ns" >&2; rc=1; }
    done
    return $rc
}

cmd_up() {
    parse_tbf "$@"
    [[ ${#REST[@]} -eq 1 ]] || bad "up needs exactly one number of hosts, got '${REST[*]:-}'"
    local k="${REST[0]}"
    [[ "$k" =~ ^[0-9]+$ && "$k" -ge 1 && "$k" -le 250 ]] || bad "up: the number of hosts must be 1..250, got '$k'"
    [[ -n "$RATE" ]] && need_tc
    if ns_exists "$BR_NS" || [[ -n "$(host_namespaces)" ]]; then
        die "hosts of prefix '$PREFIX' are already up ($(host_namespaces | tr '\n' ' ')); run 'hosts.sh down' first or set CPF_HOSTS_PREFIX"
    fi
    # from here on a failure removes what was made
    trap 'echo "hosts.sh: up failed, removing what was made" >&2; cmd_down >/dev/null 2>&1' ERR
    set -e
    ip netns add "$BR_NS"
    ip -n "$BR_NS" link set lo up
    ip -n "$BR_NS" link add br0 type bridge
    # the bridge floods multicast to every port (no snooping: DDS discovery needs no IGMP joins seen)
    ip -n "$BR_NS" link set br0 type bridge mcast_snooping 0
    ip -n "$BR_NS" link set br0 up
    local i ns
    for ((i = 1; i <= k; i++)); do
        ns="${PREFIX}h$i"
        ip netns add "$ns"
        # the veth is made inside the namespaces: no name is ever used in the root namespace
        ip -n "$ns" link add eth0 type veth peer name "h$i" netns "$BR_NS"
        ip netns exec "$ns" sh -c 'echo 1 > /proc/sys/net/ipv6/conf/all/disable_ipv6; echo 1 > /proc/sys/net/ipv6/conf/default/disable_ipv6' 2>/dev/null || true
        ip -n "$ns" link set lo up
        ip -n "$ns" addr add "$SUBNET.$i/24" dev eth0
        ip -n "$ns" link set eth0 up
        ip -n "$BR_NS" link set "h$i" master br0
        ip -n "$BR_NS" link set "h$i" up
        if [[ -n "$RATE" ]]; then apply_rate "$i" "$RATE"; fi
    done
    set +e
    trap - ERR
    echo "hosts.sh: $k hosts up: ${PREFIX}h1..${PREFIX}h$k at $SUBNET.1..$SUBNET.$k/24 on $BR_NS/br0${RATE:+, each link limited to $RATE (tbf burst $BURST latency $LATENCY)}"
}

cmd_rate() {
    parse_tbf "$@"
    [[ ${#REST[@]} -eq 1 ]] || bad "rate needs one rate (e.g. 250kbit) or 'none'"
    need_tc
    ns_exists "$BR_NS" || die "no hosts of prefix '$PREFIX' are up"
    local ns
    for ns in $(host_namespaces); do apply_rate "${ns#"${PREFIX}"h}" "${REST[0]}" || exit 1; done
    echo "hosts.sh: rate ${REST[0]} on every host of prefix '$PREFIX'"
}

cmd_list() {
    local ns
    ns_exists "$BR_NS" && echo "$BR_NS: bridge br0 ($(ip -n "$BR_NS" -o link show master br0 2>/dev/null | awk -F': ' '{print $2}' | cut -d@ -f1 | tr '\n' ' '))"
    for ns in $(host_namespaces); do
        printf '%s: %s  %s\n' "$ns" \
            "$(ip -n "$ns" -o -4 addr show dev eth0 2>/dev/null | awk '{print $4}')" \
            "$(tc -n "$ns" qdisc show dev eth0 2>/dev/null | head -n 1)"
    done
}

cmd="$1"; shift
case "$cmd" in
    up) need_tools; cmd_up "$@" ;;
    down) need_tools; [[ $# -eq 0 ]] || bad "down takes no arguments"; cmd_down ;;
    rate) need_tools; cmd_rate "$@" ;;
    list) need_tools; cmd_list ;;
    exec)
        need_tools
        [[ $# -ge 2 ]] || bad "exec needs a host and a command"
        ns="$(host_ns "$1")" || exit $?
        shift
        exec ip netns exec "$ns" "$@"
        ;;
    *) bad "unknown command '$cmd'" ;;
esac
