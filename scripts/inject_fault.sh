#!/usr/bin/env bash
# Make a vehicle of a running system fail, and print the answer.
#
#   scripts/inject_fault.sh UAV release|agent_dies [--at T] [--timeout S] [--service NAME]
#   scripts/inject_fault.sh --help
#
# release: the UAV's hook detaches from the load; agent_dies: its agent stops answering and the
# vehicle's failsafe releases the hook after uavs.failsafe_timeout. T [s sim]: when (default: the
# next step). The survivors re-plan for N - 1 (docs/faults.md). It calls
# /cpf/inject_fault (cpf_msgs/srv/InjectFault) with rclpy, so it needs no `ros2` CLI. Run it with
# the same ROS_DOMAIN_ID as the system. Exit status: 0 accepted, 1 refused (the reason is
# printed), 2 no service answered within the timeout (default 10 s).
#
# With a full ROS 2 install, the same call is:
#   ros2 service call /cpf/inject_fault cpf_msgs/srv/InjectFault "{uav_id: 3, kind: release, at: -1}"
set -euo pipefail

if [[ $# -eq 0 || "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
    sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
    [[ $# -eq 0 ]] && exit 2
    exit 0
fi

HERE="$(cd "$(dirname "$0")" && pwd)"
# Enter the project's environment unless we already are in it.
if ! python3 -c 'import rclpy, cpf_msgs, cpf_sim.inject_fault' >/dev/null 2>&1; then
    set +u
    # shellcheck disable=SC1091
    source "$(dirname "$0")/env.sh"
    set -u
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
EXE="$HERE/../ros2_ws/install/cpf_sim/lib/cpf_sim/inject_fault"
if [[ -x "$EXE" ]]; then
    exec "$EXE" "$@"
fi
exec python3 -m cpf_sim.inject_fault "$@"
