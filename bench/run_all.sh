#!/usr/bin/env bash
# Run every benchmark of issue 7, regenerate bench/results/*.json and bench/README.md.
#
# Usage: bench/run_all.sh [--quick] [--no-profile] [--only LIST]
#   --quick        short runs, one repetition each (about 6-8 minutes instead of about 12)
#   --no-profile   skip the py-spy profile (otherwise py-spy is pip-installed into .venv if missing)
#   --only LIST    comma-separated subset of: physics,single,costs,lockstep,critical,realtime,variants,
#                  comm,messages,realtime12,profile
#                  (README.md is regenerated from whatever results exist)
#   -h, --help     this help
#
# Environment: ROS_DOMAIN_ID (default: 20 + PID % 80, like scripts/test.sh), CPF_BENCH_WORKDIR
# (logs and probe data, default /tmp/cpf_bench). The machine is shared: the load average is
# recorded beside every table. Exit code: 0 if every benchmark ran (targets may be missed), 1 if one failed.
set -uo pipefail

usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; }
QUICK=false
PROFILE=true
ONLY="physics,single,costs,lockstep,critical,realtime,variants,comm,messages,realtime12,profile"
while [[ $# -gt 0 ]]; do
    case "$1" in
        -h|--help) usage; exit 0 ;;
        --quick) QUICK=true; shift ;;
        --no-profile) PROFILE=false; shift ;;
        --only) [[ $# -ge 2 ]] || { echo "run_all.sh: --only needs a list" >&2; exit 2; }; ONLY="$2"; shift 2 ;;
        *) echo "run_all.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    esac
done
want() { [[ ",$ONLY," == *",$1,"* ]]; }

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh || { echo "run_all.sh: scripts/setup.sh failed" >&2; exit 1; }
set +u
# shellcheck disable=SC1091
source scripts/env.sh
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 20 + $$ % 80 ))}"
export PYTHONDONTWRITEBYTECODE=1
mkdir -p "$HERE/results"
LOG="$HERE/results/run_all.log"
: >"$LOG"
say() { echo "$*" | tee -a "$LOG"; }

say "[bench] $(date -Is) nproc $(nproc), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg), ROS_DOMAIN_ID=$ROS_DOMAIN_ID, quick=$QUICK"
T0=$(date +%s)
FAILED=()
stage() {  # name cmd...
    local name="$1"; shift
    local t=$(date +%s)
    say ""
    say "[bench] ===== $name: $* (load $(cut -d' ' -f1-3 /proc/loadavg))"
    if "$@" 2>&1 | tee -a "$LOG"; then
        say "[bench] $name done in $(( $(date +%s) - t )) s"
    else
        say "[bench] $name FAILED after $(( $(date +%s) - t )) s"
        FAILED+=("$name")
    fi
}

if $QUICK; then
    want physics && stage physics python "$HERE/bench_physics.py" --repeats 5
    want single && stage single python -m cpf_tools.single_process --duration 5,1,1,1 --repeats 1 --out "$HERE/results/single_process.json"
    want costs && stage costs python "$HERE/ros_costs.py" --round-trips 150
    want lockstep && stage lockstep python "$HERE/lockstep.py" --quick --budget 120
    want critical && stage critical python "$HERE/critical_path.py" --duration 8 --repeats 1
    want realtime && stage realtime python "$HERE/realtime.py" --quick
    want variants && stage variants python "$HERE/variants.py" --quick --budget 40
    want comm && stage comm python "$HERE/comm_sweep.py" --quick --out "$HERE/results"
    want messages && stage messages python "$HERE/messages.py" --quick --out "$HERE/results"
    PROFILE_ARGS=(--duration 15 --seconds 4)
else
    want physics && stage physics python "$HERE/bench_physics.py"
    want single && stage single python -m cpf_tools.single_process --duration 10,4,3,2 --repeats 2,1,1,1 --out "$HERE/results/single_process.json"
    want costs && stage costs python "$HERE/ros_costs.py"
    want lockstep && stage lockstep python "$HERE/lockstep.py" --budget 240
    want critical && stage critical python "$HERE/critical_path.py" --duration 15 --repeats 2
    want realtime && stage realtime python "$HERE/realtime.py"
    want variants && stage variants python "$HERE/variants.py" --durations 10,4 --budget 90
    want comm && stage comm python "$HERE/comm_sweep.py" --out "$HERE/results"
    want messages && stage messages python "$HERE/messages.py" --out "$HERE/results"
    want realtime12 && stage realtime12 python "$HERE/realtime.py" --sizes 12 --durations 20 \
        --launch-args=--compose-agents --out realtime_n12_composed.json
    PROFILE_ARGS=(--duration 30 --seconds 8)
fi
if want profile && $PROFILE; then
    if ! command -v py-spy >/dev/null 2>&1; then
        say "[bench] installing py-spy into the venv (pip install py-spy)"
        python -m pip install -q py-spy 2>&1 | tail -n 2 | tee -a "$LOG"
    fi
    if command -v py-spy >/dev/null 2>&1; then
        stage profile python "$HERE/profile.py" "${PROFILE_ARGS[@]}"
    else
        say "[bench] py-spy unavailable: profile skipped"
    fi
fi
stage readme python "$HERE/make_readme.py"
say ""
say "[bench] total $(( $(date +%s) - T0 )) s; load $(cut -d' ' -f1-3 /proc/loadavg)"
if [[ ${#FAILED[@]} -gt 0 ]]; then
    say "[bench] failed: ${FAILED[*]}"
    exit 1
fi
exit 0
