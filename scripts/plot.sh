#!/usr/bin/env bash
# Figures (the paper's Figs. 5-9), metrics.json and summary.md of a recorded run, from the bag.
#
#   scripts/plot.sh BAG [--out DIR] [--settle S] [--snapshots K] [--dpi D]
#   scripts/plot.sh --help        (the options of cpf_tools.plot)
#
# Enters the project's environment (setting it up on a fresh machine) and runs the `plot`
# console script of cpf_tools (python -m cpf_tools.plot); `ros2 run cpf_tools plot BAG` is the
# same on a full ROS 2 install. scripts/plot.py BAG runs this script.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f "$ROOT/ros2_ws/install/setup.bash" ]]; then
    bash "$ROOT/scripts/setup.sh"
fi
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u
exec python -m cpf_tools.plot "$@"
