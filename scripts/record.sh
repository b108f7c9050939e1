#!/usr/bin/env bash
# Record the contract's topics into a standard rosbag2 directory (MCAP storage, message
# definitions embedded), readable by `ros2 bag info|play` and by `rosbags` given only the bag.
#
#   scripts/record.sh DIR [--topics T ...] [--duration S] [--uavs N]
#   scripts/record.sh --help
#
#   DIR             output bag directory; it must not exist yet (missing parents are created)
#   --topics T ...  record exactly these topics (default: /clock, /cpf/{state,mission,comm_graph,
#                   markers}, /uav<i>/{cmd,gamma,status} for every i that appears while recording)
#   --duration S    stop after S wall-clock seconds (default: until Ctrl-C / SIGINT / SIGTERM)
#   --uavs N        (own recorder) listen to /uav1..N from the start, before they appear (default 3)
#
# Where the `ros2` command exists (full ROS 2 install) this runs `ros2 bag record -s mcap`;
# otherwise the `record` tool of cpf_tools (rclpy raw subscriptions + rosbags; python -m
# cpf_tools.record, `ros2 run cpf_tools record` alike). CPF_RECORDER=python forces
# the latter. Progress (messages per topic) goes to stderr; the own recorder prints
# "[record] ready" once it listens.
set -euo pipefail

usage() { sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; }
die() { printf '[record] ERROR: %s\n' "$*" >&2; exit 2; }

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

DIR=""
TOPICS=()
DURATION=""
UAVS=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        -h|--help) usage; exit 0 ;;
        --duration)
            [[ $# -ge 2 ]] || die "--duration needs a value (seconds)"
            DURATION="$2"; shift 2 ;;
        --duration=*) DURATION="${1#*=}"; shift ;;
        --uavs)
            [[ $# -ge 2 ]] || die "--uavs needs a value"
            UAVS="$2"; shift 2 ;;
        --uavs=*) UAVS="${1#*=}"; shift ;;
        --topics)
            shift
            while [[ $# -gt 0 && "$1" != --* ]]; do TOPICS+=("$1"); shift; done
            [[ ${#TOPICS[@]} -gt 0 ]] || die "--topics needs at least one topic" ;;
        --*) die "unknown option $1 (see --help)" ;;
        *)
            [[ -z "$DIR" ]] || die "only one output directory, got '$DIR' and '$1'"
            DIR="$1"; shift ;;
    esac
done
[[ -n "$DIR" ]] || { usage >&2; die "missing the output directory DIR"; }
[[ ! -e "$DIR" ]] || die "$DIR exists already; rosbag2 output directories must be new"
mkdir -p -- "$(dirname -- "$DIR")" || die "cannot create the parent directory of $DIR"
if [[ -n "$DURATION" ]]; then
    [[ "$DURATION" =~ ^[0-9]+([.][0-9]+)?$ ]] && awk "BEGIN{exit !($DURATION > 0)}" \
        || die "--duration must be a positive number of seconds, got '$DURATION'"
fi
if [[ -n "$UAVS" && ! "$UAVS" =~ ^[0-9]+$ ]]; then die "--uavs must be a non-negative integer, got '$UAVS'"; fi
for t in "${TOPICS[@]+"${TOPICS[@]}"}"; do
    [[ "$t" == /* ]] || die "topics must be absolute names starting with '/', got '$t'"
done

# The environment: set up on a fresh machine, then enter it (harmless if already entered).
if ! command -v ros2 >/dev/null 2>&1 && [[ ! -f "$ROOT/ros2_ws/install/setup.bash" ]]; then
    bash "$ROOT/scripts/setup.sh"
fi
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u

if command -v ros2 >/dev/null 2>&1 && [[ "${CPF_RECORDER:-}" != python ]] \
        && ros2 bag record --help >/dev/null 2>&1; then
    if [[ ${#TOPICS[@]} -gt 0 ]]; then
        sel=("${TOPICS[@]}")
    else
        # --regex keeps discovering, so agents that appear late are recorded too
        sel=(--regex '^(/clock|/cpf/(state|mission|comm_graph|markers)|/uav[0-9]+/(cmd|gamma|status))$')
    fi
    printf '[record] ros2 bag record -s mcap -o %s\n' "$DIR" >&2
    if [[ -n "$DURATION" ]]; then
        # timeout forwards SIGINT/SIGTERM to the recorder and sends SIGINT at the end
        exec timeout --foreground --preserve-status -s INT -k 10 "$DURATION" ros2 bag record -s mcap -o "$DIR" "${sel[@]}"
    fi
    exec ros2 bag record -s mcap -o "$DIR" "${sel[@]}"
fi

args=("$DIR")
[[ ${#TOPICS[@]} -gt 0 ]] && args+=(--topics "${TOPICS[@]}")
[[ -n "$DURATION" ]] && args+=(--duration "$DURATION")
[[ -n "$UAVS" ]] && args+=(--uavs "$UAVS")
exec python -m cpf_tools.record "${args[@]}"
