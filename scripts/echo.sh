#!/usr/bin/env bash
# Print the messages of a topic of the running system as YAML, in the layout of `ros2 topic echo`
# (or its receive rate, as `ros2 topic hz`), with rclpy only: for machines without a `ros2` command.
#
#   scripts/echo.sh TOPIC [TYPE] [--once] [--field A.B] [--timeout S] [--hz]
#                   [--qos-reliability reliable|best_effort] [--qos-durability volatile|transient_local]
#                   [--qos-depth N] [--full-length]
#   scripts/echo.sh --help        (every option)
#
# Examples:  scripts/echo.sh /cpf/state --once
#            scripts/echo.sh /uav2/status --field path_error
#            scripts/echo.sh /cpf/state --hz
# Run it with the system's ROS_DOMAIN_ID. Exit status: 0, 1 unknown topic or type, bad field, or
# nothing received within --timeout; 2 bad arguments. It runs `python -m cpf_tools.echo`.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# The environment: set up on a fresh machine, then enter it (harmless if already entered).
if ! command -v ros2 >/dev/null 2>&1 && [[ ! -f "$ROOT/ros2_ws/install/setup.bash" ]]; then
    bash "$ROOT/scripts/setup.sh" >&2
fi
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u
# scripts/topics.sh runs this script with CPF_INSPECT_TOOL=topics: one copy of the set-up above
tool="${CPF_INSPECT_TOOL:-echo}"
unset CPF_INSPECT_TOOL
[[ "$tool" == echo || "$tool" == topics ]] || { echo "echo.sh: CPF_INSPECT_TOOL must be echo or topics, got '$tool'" >&2; exit 2; }
exec python -m "cpf_tools.$tool" "$@"
