#!/usr/bin/env bash
# Run the test suite: pure unit tests, each package's tests and the system tests in tests/, then
# list the 20 slowest tests. On a fresh machine it first sets up the environment (scripts/setup.sh).
#
#   scripts/test.sh                 everything: also the system tests, which start ROS nodes, and the slow ones
#   scripts/test.sh --quick         the pure tests only, in about 2 minutes: no process and no ROS node
#                                   started, no whole mission (pytest -m "not system and not slow";
#                                   the markers are pytest.ini's)
#   scripts/test.sh -k consensus    extra arguments go to pytest (with --quick too)
#   scripts/test.sh --help
#
# The tests run on every core (pytest-xdist; CPF_TEST_WORKERS=N for N workers, 0 for one process),
# a file's tests together and in order on one worker. Each run uses its own ROS_DOMAIN_ID (override
# with CPF_TEST_DOMAIN_ID), each worker a domain of its own (conftest.py), and DDS stays on
# localhost. The exit code is pytest's.
set -euo pipefail
quick=()
args=()
for a in "$@"; do
    case "$a" in
        -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        --quick) quick=(-m 'not system and not slow') ;;
        *) args+=("$a") ;;
    esac
done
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
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE${quick:+ (quick: the pure tests)}"
workers="${CPF_TEST_WORKERS:-$(nproc)}"
[[ "$workers" =~ ^[0-9]+$ ]] || { echo "[test] CPF_TEST_WORKERS must be a number of workers (0: one process), got '$workers'" >&2; exit 2; }
# The longest files first (a fresh-clone run's durations), then tests/, then the packages' many
# short ones: the workers start on the long ones and end together on short ones. pytest collects
# a file named twice once, where it is first named; a file no longer here is skipped.
longest=(tests/test_hosts.py tests/test_loop_data_equals_bag.py tests/test_targets_pickup.py tests/test_rejoin.py
         ros2_ws/src/cpf_sim/test/test_sim_node.py tests/test_bad_input.py tests/test_targets_teams.py
         tests/test_inspect.py tests/test_faults.py tests/test_targets_faults.py tests/test_realtime_equals_lockstep.py
         tests/test_targets_radio.py tests/test_latency.py tests/test_signals.py)
dirs=()
for d in "${longest[@]}" tests ros2_ws/src/*/test bench analysis; do [[ -e "$d" ]] && dirs+=("$d"); done
exec python -m pytest -p no:cacheprovider --import-mode=importlib -q -rfEs --durations=20 \
    -n "$workers" --dist loadfile --no-loadscope-reorder "${quick[@]}" "${dirs[@]}" "${args[@]}"
