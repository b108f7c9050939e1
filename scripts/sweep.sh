#!/usr/bin/env bash
# A sweep over a YAML grid (scenario parameters x seeds) on the single-process loop, as Dask tasks:
# a results table and a heat map (docs/sweeps.md).
#
#   scripts/sweep.sh GRID.yaml [--out DIR] [--workers 2 | --scheduler tcp://host:8786] [--dry-run]
#   scripts/sweep.sh --help        (the options of cpf_tools.sweep)
#
# Enters the project's environment (setting it up on a fresh machine) and runs the `sweep`
# console script of cpf_tools (python -m cpf_tools.sweep); `ros2 run cpf_tools sweep GRID.yaml`
# is the same on a full ROS 2 install.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f "$ROOT/ros2_ws/install/setup.bash" ]]; then
    bash "$ROOT/scripts/setup.sh"
fi
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u
exec python -m cpf_tools.sweep "$@"
