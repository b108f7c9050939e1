#!/usr/bin/env bash
# Swap the communication graph of a running system and print the answer.
#
#   scripts/set_graph.sh complete|line|ring|star|FILE.yaml [--timeout S] [--service NAME] [--at-time T]
#   scripts/set_graph.sh --help
#
# FILE.yaml holds {ids: [1, 2, 3], edges: [[1, 2], [2, 3]]}. It calls /cpf/set_comm_graph
# (cpf_msgs/srv/SetCommGraph) with rclpy, so it needs no `ros2` CLI. Run it with the same
# ROS_DOMAIN_ID as the system. Exit status: 0 accepted, 1 rejected (the reason is printed),
# 2 no service answered within the timeout (default 10 s).
#
# With a full ROS 2 install, the same call is:
#   ros2 service call /cpf/set_comm_graph cpf_msgs/srv/SetCommGraph "{preset: line}"
set -euo pipefail

if [[ $# -eq 0 || "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
    sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'
    [[ $# -eq 0 ]] && exit 2
    exit 0
fi

HERE="$(cd "$(dirname "$0")" && pwd)"
# Enter the project's environment unless we already are in it.
if ! python3 -c 'import rclpy, cpf_msgs, cpf_mission.set_graph' >/dev/null 2>&1; then
    set +u
    # shellcheck disable=SC1091
    source "$(dirname "$0")/env.sh"
    set -u
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
EXE="$HERE/../ros2_ws/install/cpf_mission/lib/cpf_mission/set_graph"
if [[ -x "$EXE" ]]; then
    exec "$EXE" "$@"
fi
exec python3 -m cpf_mission.set_graph "$@"
