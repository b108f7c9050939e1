#!/usr/bin/env bash
# Run the whole test suite: pure unit tests, each package's tests and the system tests in tests/.
# On a fresh machine it first sets up the environment (scripts/setup.sh).
#
#   scripts/test.sh                 everything
#   scripts/test.sh -k consensus    extra arguments go to pytest
#   scripts/test.sh --help
#
# Each run uses its own ROS_DOMAIN_ID (override with CPF_TEST_DOMAIN_ID) and keeps DDS on
# localhost. The exit code is pytest's.
set -euo pipefail
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
    sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
    exit 0
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
set +u
# shellcheck disable=SC1091
source scripts/env.sh
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# A domain of our own for this run: 20..99, from the PID, unless given.
export ROS_DOMAIN_ID="${CPF_TEST_DOMAIN_ID:-$(( 20 + $$ % 80 ))}"
export PYTHONDONTWRITEBYTECODE=1
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
mapfile -t dirs < <(ls -d ros2_ws/src/*/test tests bench analysis 2>/dev/null)
exec python -m pytest -p no:cacheprovider --import-mode=importlib -q -rfEs "${dirs[@]}" "$@"
