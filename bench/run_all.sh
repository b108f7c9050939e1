#!/usr/bin/env bash
# Run every benchmark, write bench/results/*.json, then regenerate bench/README.md from them
# (make_readme.py, which refuses any input not from the current commit). ONE command for the
# whole report; its measured duration is stated in bench/README.md ("Run"), and only there.
#
# Usage: bench/run_all.sh [--quick] [--no-profile] [--only LIST]
#   --quick        rehearsal: short runs, one repetition each, into a scratch directory
#                  ($CPF_BENCH_WORKDIR/results-quick, with its own README.md, marked NOT CURRENT
#                  where it is); bench/results and bench/README.md are left alone. A dirty tree is allowed.
#   --no-profile   skip the py-spy profile (otherwise py-spy is pip-installed into .venv if missing)
#   --only LIST    comma-separated subset of: physics,single,lockstep,critical,realtime,messages,
#                  realtime12,sizing,sweep,versus,transport,profile (the report is regenerated from whatever results exist)
#   -h, --help     this help
#
# A full run refuses to start on a dirty tree (changes outside bench/results and bench/README.md):
# its results would belong to no commit. Commit first, run, then commit bench/results and
# bench/README.md (and docs/benchmarks.md, whose headline block make_readme.py rewrites).
# Environment: ROS_DOMAIN_ID (default: 20 + PID % 80, like scripts/test.sh), CPF_BENCH_WORKDIR
# (logs and probe data, default /tmp/cpf_bench). Exit code: 0 if every benchmark ran and the
# report was written (targets may be missed), 1 otherwise, 2 on bad usage.
set -uo pipefail

usage() { sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; }
QUICK=false
PROFILE=true
ALL="physics,single,lockstep,critical,realtime,messages,realtime12,sizing,sweep,versus,transport,profile"
ONLY="$ALL"
ARGS=("$@")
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
for s in ${ONLY//,/ }; do
    [[ ",$ALL," == *",$s,"* ]] || { echo "run_all.sh: unknown stage '$s' in --only (stages: $ALL)" >&2; exit 2; }
done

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
WORKDIR="${CPF_BENCH_WORKDIR:-/tmp/cpf_bench}"
README_ARGS=()
if $QUICK; then
    export CPF_BENCH_RESULTS="$WORKDIR/results-quick"
    rm -rf "$CPF_BENCH_RESULTS"
    README_ARGS=(--mark-stale)
else
    export CPF_BENCH_RESULTS="$HERE/results"
    python "$HERE/_common.py" --check-clean || {
        echo "run_all.sh: refusing a full run on a dirty tree (commit first, or rehearse with --quick)" >&2; exit 1; }
fi
RES="$CPF_BENCH_RESULTS"
mkdir -p "$RES" "$WORKDIR"
# a whole run replaces every result (a benchmark skipped now must not leave an old file behind)
[[ "$ONLY" == "$ALL" ]] && rm -f "$RES"/*.json
LOG="$RES/run_all.log"
: >"$LOG"
STAGES="$WORKDIR/run_all.stages"
: >"$STAGES"
say() { echo "$*" | tee -a "$LOG"; }
python "$HERE/_common.py" --start-run "$WORKDIR/run_all.start.json" -- "${ARGS[@]}" || exit 1

say "[bench] $(date -Is) nproc $(nproc), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg), ROS_DOMAIN_ID=$ROS_DOMAIN_ID, quick=$QUICK, results in $RES"
T0=$(date +%s)
FAILED=()
stage() {  # name cmd...
    local name="$1"; shift
    local t=$(date +%s)
    say ""
    say "[bench] ===== $name: $* (load $(cut -d' ' -f1-3 /proc/loadavg))"
    if "$@" 2>&1 | tee -a "$LOG"; then
        say "[bench] $name done in $(( $(date +%s) - t )) s"
        echo "$name $(( $(date +%s) - t )) ok" >>"$STAGES"
    else
        say "[bench] $name FAILED after $(( $(date +%s) - t )) s"
        echo "$name $(( $(date +%s) - t )) failed" >>"$STAGES"
        FAILED+=("$name")
    fi
}

if $QUICK; then
    want physics && stage physics python "$HERE/bench_physics.py" --repeats 3 --sizes 1,3,12
    want single && stage single python "$HERE/baseline.py" --sizes 3,12 --duration 2,1 --repeats 1
    want lockstep && stage lockstep python "$HERE/lockstep.py" --sizes 3,12 --durations 4,1 --repeats 1 \
        --record-durations 4,1 --budget 60
    want critical && stage critical python "$HERE/critical_path.py" --duration 4 --repeats 1
    want realtime && stage realtime python "$HERE/realtime.py" --sizes 3 --durations 3
    want messages && stage messages python "$HERE/messages.py" --quick
    want realtime12 && stage realtime12 python "$HERE/realtime.py" --sizes 12 --durations 2 \
        --launch-args=--compose-agents --out realtime_n12_composed.json
    want sizing && stage sizing python "$HERE/sizing.py" --quick --out sizing.json
    want sweep && stage sweep python "$HERE/sweep.py" --cases 8 --duration 6
    want versus && stage versus python "$HERE/versus.py" --quick
    want transport && stage transport python "$HERE/transport.py" --quick
    PROFILE_ARGS=(--duration 10 --seconds 2)
else
    want physics && stage physics python "$HERE/bench_physics.py"
    want single && stage single python "$HERE/baseline.py" --duration 10,4,3,2 --repeats 2,1,1,1
    want lockstep && stage lockstep python "$HERE/lockstep.py" --budget 240
    want critical && stage critical python "$HERE/critical_path.py" --duration 15 --repeats 2
    want realtime && stage realtime python "$HERE/realtime.py"
    want messages && stage messages python "$HERE/messages.py"
    want realtime12 && stage realtime12 python "$HERE/realtime.py" --sizes 12 --durations 20 \
        --launch-args=--compose-agents --out realtime_n12_composed.json
    want sizing && stage sizing python "$HERE/sizing.py" --busy-core --out sizing.json
    want sweep && stage sweep python "$HERE/sweep.py"
    want versus && stage versus python "$HERE/versus.py"
    want transport && stage transport python "$HERE/transport.py"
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
TOTAL=$(( $(date +%s) - T0 ))
python "$HERE/_common.py" --finish-run "$WORKDIR/run_all.start.json" --total "$TOTAL" --stages "$STAGES" \
    --quick "$QUICK" || FAILED+=("run_all.json")
stage readme python "$HERE/make_readme.py" "${README_ARGS[@]}"
say ""
say "[bench] total $TOTAL s (the report included: $(( $(date +%s) - T0 )) s); load $(cut -d' ' -f1-3 /proc/loadavg)"
if [[ ${#FAILED[@]} -gt 0 ]]; then
    say "[bench] failed: ${FAILED[*]}"
    exit 1
fi
exit 0
