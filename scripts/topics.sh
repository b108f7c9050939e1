#!/usr/bin/env bash
# List the topics of the running system with their types, and the nodes that publish and
# subscribe to each with their QoS, like `ros2 topic list -t` and `ros2 topic info -v`, with
# rclpy only: for machines without a `ros2` command.
#
#   scripts/topics.sh [TOPIC] [-t|--show-types] [-v|--verbose] [--wait S] [-a]
#   scripts/topics.sh --help      (every option)
#
# Examples:  scripts/topics.sh -t                  every topic with its type
#            scripts/topics.sh -v /uav3/gamma      who publishes it, which agents listen to it
#            scripts/topics.sh /cpf/state          type and publisher / subscription counts
# It waits --wait seconds (default 2) for discovery. Run it with the system's ROS_DOMAIN_ID.
# Exit status: 0, 1 unknown TOPIC, 2 bad arguments. It runs `python -m cpf_tools.topics`.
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
exec python -m cpf_tools.topics "$@"
