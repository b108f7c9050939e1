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
# Exit status: 0, 1 unknown TOPIC, 2 bad arguments. It runs `python -m cpf_tools.topics`
# (through scripts/echo.sh, which enters the environment).
set -euo pipefail
# the environment is set up and entered by scripts/echo.sh, which then runs cpf_tools.topics
CPF_INSPECT_TOOL=topics exec bash "$(dirname "${BASH_SOURCE[0]}")/echo.sh" "$@"
