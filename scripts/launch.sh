#!/usr/bin/env bash
# Start the cooperative path-following system: the sim, the mission and one agent per UAV,
# each as its own process with its own log file. Ctrl-C, the end of the mission, or the death
# of any node stops them all; no process is left behind.
#
# Usage: scripts/launch.sh [options]
#   --uavs N             number of UAVs (default: as in the scenario, 3 for the paper's)
#   --graph G            initial communication graph: complete|line|ring|star|FILE.yaml
#                        (default: as in the scenario)
#   --law L              the agents' law: paper|tilt (docs/load_control.md; default: the
#                        scenario's load_control.law, paper in paper.yaml)
#   --duration S         simulated seconds to run (default: the scenario's duration; 0 = until Ctrl-C)
#   --realtime           pace the sim by the wall clock at 100 Hz (default: lockstep, as fast as
#                        the machine allows, and deterministic). A command that has not arrived
#                        when its step is due is waited for: the sim's clock slows (RTF < 1) and no
#                        command acts later than its latency (--realtime-policy pace)
#   --realtime-policy P  pace (default) | stop (end the run, exit code 4, at the first late
#                        command) | hold (integrate the newest command however old: comparison only)
#   --latency D          state-to-command latency in physics steps: the command for state k acts
#                        from step k + D (estimation, compute and the link to the autopilot of a
#                        real vehicle); D for every UAV or D1,D2,...,DN (default: the scenario's
#                        uavs.latency_steps, 0). In realtime it is also the time an agent has to
#                        answer: D steps let the agents compute while the sim steps
#   --record DIR         record every topic of the contract into a rosbag2 (MCAP) at DIR
#   --config FILE.yaml   scenario file (masses, wire lengths, gains, path, profile, formation);
#                        default config/paper.yaml (the paper's Sec. VIII)
#   --nodes LIST         start only these: comma-separated from sim, mission, agents, uav<i>
#                        (default: sim,mission,agents)
#   --log-dir DIR        where the node logs go (default: runs/<date-time>/)
#   --compose-agents     run the agents in ONE process (cpf_agent's `composed_agents`, one executor) instead
#                        of one process each: less memory and CPU on one machine, and faster
#                        for large teams; the nodes and topics are the same
#   --clock-rate HZ      publish /clock at HZ of simulated time (default: every physics step).
#                        No node of the system takes /clock (they run on the time in /cpf/state);
#                        it is for the recorder and tools on sim time (rviz2, rqt, set_graph
#                        --at-time): a lower rate costs them less, and their ROS time then
#                        advances in ticks
#   --comm-threshold M   broadcast an agent's gamma when it drifts from its neighbours' estimate
#                        by more than M metres (0: on every step, the paper's exchange)
#   --comm-heartbeat S   ... and at least every S seconds of sim time
#   --comm-repeat N      after a threshold broadcast, N fresh ones ...
#   --comm-repeat-interval S   ... S seconds of sim time apart (a lost one is not the last word)
#   --comm-delay S       least delay of every link, in seconds of sim time
#   --comm-jitter S      the delay is drawn per message in [delay, delay + S): messages can
#                        overtake one another; an agent uses the newest that has arrived
#   --comm-loss P        long-run loss probability of every link (0..1), deterministic given the seed
#   --comm-burst S       losses come in bursts of S seconds on average (Gilbert-Elliott: a link
#                        loses everything in its bad state); 0: each message lost independently
#   --comm-outage SPEC   links down for the broadcasts of [T1, T2) s of sim time: UAV:T1:T2 (every
#                        link of that UAV) or FROM>TO:T1:T2 (one directed link); repeat the option
#                        for several; 'none' drops the scenario's outages
#   --comm-seed N        seed of the link draws (default: the scenario's comm: section for all)
#   --slow-agent I:S     agent I takes S more seconds (wall) for every answer: a slower onboard
#                        computer, on purpose, to see what realtime does when one cannot keep up
#                        (with --compose-agents the whole process waits: one executor)
#   --fault K:KIND:T     vehicle K fails at T s of sim time; KIND release (its hook detaches from the
#                        load) or agent_dies (its agent stops answering; the vehicle's failsafe
#                        releases the hook after uavs.failsafe_timeout). The survivors re-plan for
#                        N - 1 and carry on. Repeat for several (default: the scenario's faults:).
#                        More while it runs: scripts/inject_fault.sh (docs/faults.md)
#   --failsafe-timeout S a vehicle whose command has been held S s of sim time releases its hook
#                        (default: the scenario's uavs.failsafe_timeout, 0.5); 0: never, so that a
#                        killed agent, restarted by hand, can rejoin (with --keep-going)
#   --keep-going         the death of an agent does not end the run: the rest of the team flies on
#                        and the sim holds that UAV's last command, flagged stale, until its
#                        failsafe releases the hook and the team re-plans without it (a restarted
#                        agent rejoins if that has not happened: --failsafe-timeout 0 keeps it).
#                        Without it the death of any node stops them all
#   --quiet              no live progress line
#   -h, --help           this help
#
# Stopping: Ctrl-C, or SIGTERM, SIGINT or SIGHUP to launch.sh, stops every node and prints the
# summary. A run started in the background from a script (`scripts/launch.sh &`) has SIGINT
# ignored by bash's rules: stop it with `kill -TERM <pid>` (or `kill %1`). If launch.sh itself
# is killed (even with SIGKILL), every node it started exits within a second: they are started
# with CPF_PARENT_PID and exit when it dies.
# Environment: ROS_DOMAIN_ID (default 0) is used as given; ROS_AUTOMATIC_DISCOVERY_RANGE
# defaults to LOCALHOST (set it to SUBNET to spread the nodes over machines).
# Exit code: 0 at the end of the mission, 130 on SIGINT (Ctrl-C), 143 on SIGTERM, 129 on SIGHUP,
# 1 when a node died (its name is printed), 2 for a bad option or scenario, 4 when the sim stopped a
# realtime run that fell behind (--realtime-policy stop).
set -uo pipefail

usage() { sed -n '2,70p' "$0" | sed 's/^# \{0,1\}//'; }
die() { printf 'launch.sh: %s\n' "$*" >&2; exit 2; }

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
UAVS=""
GRAPH=""
LAW=""
DURATION=""
REALTIME=false
RECORD=""
CONFIG="$ROOT/config/paper.yaml"
NODES="sim,mission,agents"
LOGDIR=""
QUIET=false
CLOCK_RATE=""
LATENCY=""
RT_POLICY=""
SLOW=""
FAULTS=""
FAILSAFE=""
COMPOSE=false
KEEP_GOING=false
COMM_ARGS=()
OUTAGES=""

while [[ $# -gt 0 ]]; do
    case "$1" in
        -h|--help) usage; exit 0 ;;
        --uavs) [[ $# -ge 2 ]] || die "--uavs needs a number"; UAVS="$2"; shift 2 ;;
        --graph) [[ $# -ge 2 ]] || die "--graph needs complete|line|ring|star|FILE.yaml"; GRAPH="$2"; shift 2 ;;
        --law) [[ $# -ge 2 ]] || die "--law needs paper|tilt"; LAW="$2"; shift 2 ;;
        --duration) [[ $# -ge 2 ]] || die "--duration needs seconds"; DURATION="$2"; shift 2 ;;
        --realtime) REALTIME=true; shift ;;
        --record) [[ $# -ge 2 ]] || die "--record needs a directory"; RECORD="$2"; shift 2 ;;
        --config) [[ $# -ge 2 ]] || die "--config needs a YAML file"; CONFIG="$2"; shift 2 ;;
        --nodes) [[ $# -ge 2 ]] || die "--nodes needs a list"; NODES="$2"; shift 2 ;;
        --log-dir) [[ $# -ge 2 ]] || die "--log-dir needs a directory"; LOGDIR="$2"; shift 2 ;;
        --quiet) QUIET=true; shift ;;
        --compose-agents) COMPOSE=true; shift ;;
        --keep-going) KEEP_GOING=true; shift ;;
        --comm-threshold|--comm-heartbeat|--comm-repeat|--comm-repeat-interval|--comm-delay|--comm-jitter|--comm-loss|--comm-burst|--comm-seed)
            [[ $# -ge 2 ]] || die "$1 needs a value"
            [[ "$2" =~ ^[0-9]+([.][0-9]+)?([eE][-+]?[0-9]+)?$ ]] || die "$1 must be a non-negative number, got '$2'"
            key="${1#--comm-}"; COMM_ARGS+=(-p "comm_${key//-/_}:=$2"); shift 2 ;;
        --comm-outage)
            [[ $# -ge 2 ]] || die "--comm-outage needs UAV:T1:T2 or FROM>TO:T1:T2"
            [[ "$2" == none || "$2" =~ ^[0-9]+(\>[0-9]+)?:[0-9]+([.][0-9]+)?:[0-9]+([.][0-9]+)?$ ]] \
                || die "--comm-outage must be UAV:T1:T2 or FROM>TO:T1:T2 (seconds of sim time), got '$2'"
            OUTAGES="${OUTAGES:+$OUTAGES,}$2"; shift 2 ;;
        --clock-rate) [[ $# -ge 2 ]] || die "--clock-rate needs a rate in Hz"; CLOCK_RATE="$2"; shift 2 ;;
        --latency) [[ $# -ge 2 ]] || die "--latency needs steps (D or D1,...,DN)"
            [[ "$2" =~ ^[0-9]+(,[0-9]+)*$ ]] || die "--latency must be whole steps, D or D1,...,DN, got '$2'"
            LATENCY="$2"; shift 2 ;;
        --slow-agent) [[ $# -ge 2 ]] || die "--slow-agent needs I:SECONDS"
            [[ "$2" =~ ^[0-9]+:[0-9]+([.][0-9]+)?$ ]] || die "--slow-agent must be I:SECONDS, got '$2'"
            SLOW="${SLOW:+$SLOW,}$2"; shift 2 ;;
        --fault) [[ $# -ge 2 ]] || die "--fault needs UAV:KIND:TIME"
            [[ "$2" =~ ^[0-9]+:(release|agent_dies):[0-9]+([.][0-9]+)?$ ]] \
                || die "--fault must be UAV:KIND:TIME with KIND release or agent_dies and TIME in seconds of sim time, got '$2'"
            FAULTS="${FAULTS:+$FAULTS,}$2"; shift 2 ;;
        --failsafe-timeout) [[ $# -ge 2 ]] || die "--failsafe-timeout needs seconds"
            [[ "$2" =~ ^[0-9]+([.][0-9]+)?$ ]] || die "--failsafe-timeout must be seconds >= 0, got '$2'"
            FAILSAFE="$2"; shift 2 ;;
        --realtime-policy) [[ $# -ge 2 ]] || die "--realtime-policy needs pace|stop|hold"
            [[ "$2" =~ ^(pace|stop|hold)$ ]] || die "--realtime-policy must be pace, stop or hold, got '$2'"
            RT_POLICY="$2"; shift 2 ;;
        *) die "unknown option '$1' (see --help)" ;;
    esac
done

# ------------------------------------------------------------------ validate the options
if [[ -n "$UAVS" ]] && ! [[ "$UAVS" =~ ^[0-9]+$ && "$UAVS" -ge 1 && "$UAVS" -le 64 ]]; then
    die "--uavs must be an integer from 1 to 64, got '$UAVS'"
fi
if [[ -n "$DURATION" ]] && ! [[ "$DURATION" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    die "--duration must be a non-negative number of seconds, got '$DURATION'"
fi
if [[ -n "$CLOCK_RATE" ]] && ! [[ "$CLOCK_RATE" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
    die "--clock-rate must be a non-negative number of Hz, got '$CLOCK_RATE'"
fi
case "$LAW" in
    ""|paper|tilt) ;;
    *) die "--law: '$LAW' is not paper|tilt" ;;
esac
case "$GRAPH" in
    ""|complete|line|ring|star) ;;
    *) [[ -f "$GRAPH" ]] || die "--graph: '$GRAPH' is neither complete|line|ring|star nor an existing YAML file"
       GRAPH="$(cd "$(dirname "$GRAPH")" && pwd)/$(basename "$GRAPH")" ;;
esac
[[ -f "$CONFIG" ]] || die "--config: no such file '$CONFIG'"
CONFIG="$(cd "$(dirname "$CONFIG")" && pwd)/$(basename "$CONFIG")"
if [[ -n "$RECORD" && -e "$RECORD" ]]; then die "--record: '$RECORD' already exists (rosbag2 wants a new directory)"; fi

# ------------------------------------------------------------------ environment
bash "$ROOT/scripts/setup.sh" || die "setup failed (see above)"
set +u
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-0}"
export PYTHONUNBUFFERED=1 RCUTILS_COLORIZED_OUTPUT=0

# The number of UAVs as the scenario (rescaled by --uavs) has it.
N="$(python3 - "$CONFIG" "${UAVS:-0}" <<'EOF'
import sys
from cpf_core.scenario import ScenarioError, load_scenario
try:
    s = load_scenario(sys.argv[1], uav_count=int(sys.argv[2]) or None)
except ScenarioError as e:
    print(f"launch.sh: invalid scenario {sys.argv[1]}: {e}", file=sys.stderr)
    sys.exit(1)
print(s.n)
EOF
)" || exit 2
for entry in ${FAULTS//,/ }; do
    (( ${entry%%:*} >= 1 && ${entry%%:*} <= N )) || die "--fault $entry: no UAV ${entry%%:*} (UAVs 1..$N)"
done
for entry in ${SLOW//,/ }; do
    (( ${entry%%:*} >= 1 && ${entry%%:*} <= N )) || die "--slow-agent $entry: no UAV ${entry%%:*} (UAVs 1..$N)"
done
if [[ "$LATENCY" == *,* ]]; then
    IFS=, read -ra lat <<< "$LATENCY"
    (( ${#lat[@]} == N )) || die "--latency $LATENCY: give one value or $N (one per UAV), got ${#lat[@]}"
fi

# Which nodes to start.
want_sim=false; want_mission=false; agents=()
IFS=',' read -r -a parts <<<"$NODES"
for p in "${parts[@]}"; do
    case "$p" in
        sim) want_sim=true ;;
        mission) want_mission=true ;;
        agents) for ((i = 1; i <= N; i++)); do agents+=("$i"); done ;;
        uav[0-9]*) i="${p#uav}"; [[ "$i" =~ ^[0-9]+$ && "$i" -ge 1 && "$i" -le "$N" ]] || die "--nodes: '$p' is not a UAV of this scenario (1..$N)"; agents+=("$i") ;;
        "") ;;
        *) die "--nodes: unknown node '$p' (use sim, mission, agents, uav<i>)" ;;
    esac
done
if ! $want_sim && ! $want_mission && [[ ${#agents[@]} -eq 0 ]]; then die "--nodes: nothing to start"; fi

LOGDIR="${LOGDIR:-$ROOT/runs/$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$LOGDIR" || die "cannot create the log directory $LOGDIR"
INSTALL="$ROOT/ros2_ws/install"

# ------------------------------------------------------------------ process management
declare -A NAME_OF=()
declare -A IS_AGENT=()
PIDS=()
MONITOR_PID=""
RECORD_PID=""
SIM_PID=""

start() {  # name logfile cmd...
    local name="$1" log="$2"; shift 2
    setsid "$@" >"$log" 2>&1 </dev/null &
    local pid=$!
    NAME_OF[$pid]="$name"
    PIDS+=("$pid")
    LAST_PID=$pid
}

stop_pid() {  # pid [grace seconds]
    local pid="$1" grace="${2:-5}"
    kill -0 "$pid" 2>/dev/null || return 0
    kill -INT -- "-$pid" 2>/dev/null || kill -INT "$pid" 2>/dev/null
    local t=0
    while kill -0 "$pid" 2>/dev/null && (( t < grace * 10 )); do sleep 0.1; t=$((t + 1)); done
    if kill -0 "$pid" 2>/dev/null; then
        kill -KILL -- "-$pid" 2>/dev/null || kill -KILL "$pid" 2>/dev/null
    fi
    wait "$pid" 2>/dev/null || true
}

STOPPED=false
stop_all() {
    $STOPPED && return 0
    STOPPED=true
    # the monitor first, so that it prints its summary, then the nodes, the recorder last
    [[ -n "$MONITOR_PID" ]] && stop_pid "$MONITOR_PID" 5
    for pid in "${PIDS[@]}"; do
        [[ "$pid" == "$RECORD_PID" || "$pid" == "$MONITOR_PID" ]] && continue
        kill -INT -- "-$pid" 2>/dev/null || true
    done
    for pid in "${PIDS[@]}"; do
        [[ "$pid" == "$RECORD_PID" || "$pid" == "$MONITOR_PID" ]] && continue
        stop_pid "$pid" 5
    done
    [[ -n "$RECORD_PID" ]] && stop_pid "$RECORD_PID" 15
    return 0
}
on_signal() {  # NAME CODE
    echo "" >&2
    echo "launch.sh: $1, stopping all nodes" >&2
    trap '' INT TERM HUP        # a second signal does not cut the clean stop short
    stop_all
    [[ -f "$LOGDIR/summary.txt" ]] && cat "$LOGDIR/summary.txt"
    [[ -n "$RECORD" ]] && echo "launch.sh: bag written to $RECORD"
    exit "$2"
}
trap 'on_signal SIGINT 130' INT
trap 'on_signal SIGTERM 143' TERM
trap 'on_signal SIGHUP 129' HUP
trap stop_all EXIT
# Every node started below exits when this shell dies, however it dies (cpf_core.ros.spin.exit_with_parent).
export CPF_PARENT_PID=$$

# ------------------------------------------------------------------ start
echo "launch.sh: $N UAVs, scenario $CONFIG, ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $LOGDIR"
mode_args=(-p "realtime:=$REALTIME")

recorder_says() {  # WORD: wait up to 60 s for "[record] WORD" in the recorder's log (0: seen)
    local k
    for ((k = 0; k < 600; k++)); do
        grep -q "\[record\] $1" "$LOGDIR/recorder.log" 2>/dev/null && return 0
        kill -0 "$RECORD_PID" 2>/dev/null || break
        sleep 0.1
    done
    grep -q "\[record\] $1" "$LOGDIR/recorder.log" 2>/dev/null
}

if [[ -n "$RECORD" ]]; then
    start recorder "$LOGDIR/recorder.log" bash "$ROOT/scripts/record.sh" "$RECORD" --uavs "$N"; RECORD_PID=$LAST_PID
    # wait until it listens, so that no step is lost (a deadline, not a guess)
    if ! recorder_says ready; then
        echo "launch.sh: the recorder did not come up; see $LOGDIR/recorder.log" >&2
        tail -n 20 "$LOGDIR/recorder.log" >&2
        exit 1
    fi
    echo "launch.sh: recording to $RECORD"
fi
common=(-p "scenario:=$CONFIG")
[[ -n "$UAVS" ]] && common+=(-p "uav_count:=$UAVS")

if $want_mission; then
    margs=("${common[@]}" "${COMM_ARGS[@]+"${COMM_ARGS[@]}"}")
    [[ -n "$GRAPH" ]] && margs+=(-p "graph:=$GRAPH")
    [[ -n "$LAW" ]] && margs+=(-p "law:=$LAW")
    [[ -n "$OUTAGES" ]] && margs+=(-p "comm_outages:=$OUTAGES")
    start mission "$LOGDIR/mission.log" "$INSTALL/cpf_mission/lib/cpf_mission/mission" --ros-args "${margs[@]}"
fi
# The agents are clocked by /cpf/state and stamp with its sim time: they take no /clock.
if $COMPOSE && [[ ${#agents[@]} -gt 0 ]]; then
    ids="$(IFS=,; echo "${agents[*]}")"
    start "agents (UAVs $ids)" "$LOGDIR/agents.log" "$INSTALL/cpf_agent/lib/cpf_agent/composed_agents" --ids "$ids" \
        --slow "$SLOW"
    IS_AGENT[$LAST_PID]=1
else
    for i in "${agents[@]}"; do
        extra=()
        for entry in ${FAULTS//,/ }; do
    (( ${entry%%:*} >= 1 && ${entry%%:*} <= N )) || die "--fault $entry: no UAV ${entry%%:*} (UAVs 1..$N)"
done
for entry in ${SLOW//,/ }; do [[ "${entry%%:*}" == "$i" ]] && extra=(-p "extra_compute:=${entry#*:}"); done
        start "uav$i/agent" "$LOGDIR/agent$i.log" "$INSTALL/cpf_agent/lib/cpf_agent/agent" --ros-args \
            -p "uav_id:=$i" "${extra[@]+"${extra[@]}"}"
        IS_AGENT[$LAST_PID]=1
    done
fi
if $want_sim && [[ -n "$RECORD" ]] && { $want_mission || [[ ${#agents[@]} -gt 0 ]]; }; then
    # the sim last, once the recorder has discovered the mission's and the agents' publishers:
    # otherwise a slow discovery loses their first messages from the bag (a deadline, not a guess)
    recorder_says matched || \
        echo "launch.sh: warning: the recorder has not discovered every agent within 60 s; starting the sim anyway" >&2
fi
if $want_sim; then
    sargs=("${common[@]}" "${mode_args[@]}")
    [[ -n "$DURATION" ]] && sargs+=(-p "duration:=$DURATION")
    [[ -n "$CLOCK_RATE" ]] && sargs+=(-p "clock_rate:=$CLOCK_RATE")
    [[ -n "$LATENCY" ]] && sargs+=(-p "latency_steps:=\"$LATENCY\"")
    [[ -n "$RT_POLICY" ]] && sargs+=(-p "realtime_policy:=$RT_POLICY")
    [[ -n "$FAULTS" ]] && sargs+=(-p "faults:=\"$FAULTS\"")
    [[ -n "$FAILSAFE" ]] && sargs+=(-p "failsafe_timeout:=$FAILSAFE")
    # the sim leaves step 0 only once the agents, the monitor and, with a recording, the recorder
    # subscribe to /cpf/state, so that the monitor's summary and the bag hold every step (a short
    # lockstep run on a busy machine was over before the monitor, at nice 10, had matched: its
    # summary said "no state received"); startup_timeout bounds the wait. The composed agents
    # share one subscription (composed_agents fans each state out to its nodes).
    nagent_subs=${#agents[@]}; $COMPOSE && (( nagent_subs > 0 )) && nagent_subs=1
    subs=$(( nagent_subs + 1 )); [[ -n "$RECORD" ]] && subs=$(( subs + 1 ))
    sargs+=(-p "min_subscribers:=$subs")
    start sim "$LOGDIR/sim.log" "$INSTALL/cpf_sim/lib/cpf_sim/sim" --ros-args "${sargs[@]}"; SIM_PID=$LAST_PID
fi
if $want_sim; then   # the monitor follows /cpf/state: only where the sim runs (not on agent-only hosts)
    margs=(--uavs "$N" --summary "$LOGDIR/summary.txt")
    $QUIET && margs+=(--quiet)
    # the monitor is not a node of the system; its death is not fatal. It runs at a lower CPU
    # priority (nice 10): it wakes on every state, and on a small machine it would otherwise
    # compete with the agents for the cores while they answer the step
    setsid nice -n 10 "$INSTALL/cpf_tools/lib/cpf_tools/monitor" "${margs[@]}" </dev/null &
    MONITOR_PID=$!
fi

# ------------------------------------------------------------------ wait
forget() {  # PID: no longer waited for (it ended as it may)
    local keep=() pid
    for pid in "${PIDS[@]}"; do [[ "$pid" != "$1" ]] && keep+=("$pid"); done
    PIDS=("${keep[@]+"${keep[@]}"}")
}
rc=0
while :; do
    dead=""
    wait -n -p dead "${PIDS[@]}" 2>/dev/null
    code=$?
    [[ -z "$dead" ]] && break
    name="${NAME_OF[$dead]}"
    if [[ "$dead" == "$SIM_PID" && $code -eq 0 ]]; then
        echo "launch.sh: mission complete (sim finished)"
        break
    fi
    if [[ "$dead" == "$SIM_PID" && $code -eq 4 ]]; then
        echo "launch.sh: the sim ended the run: realtime could not keep up with the latency (--realtime-policy stop; the reason is in $LOGDIR/sim.log)" >&2
        grep -h 'realtime is late' "$LOGDIR/sim.log" | tail -n 1 >&2
        rc=4
        break
    fi
    if [[ -n "${IS_AGENT[$dead]:-}" && $code -eq 0 ]]; then
        # an agent exits 0 when the sim announces the end of the mission (SystemState.finished):
        # the sim ends the run; agents started without it (on another machine) end it themselves
        forget "$dead"
        still=0
        for pid in "${PIDS[@]}"; do [[ -n "${IS_AGENT[$pid]:-}" ]] && still=$((still + 1)); done
        if (( still == 0 )) && ! $want_sim; then
            echo "launch.sh: mission complete (the sim announced the end; every agent finished)"
            break
        fi
        [[ ${#PIDS[@]} -gt 0 ]] && continue
        break
    fi
    if $KEEP_GOING && [[ -n "${IS_AGENT[$dead]:-}" ]]; then
        echo "launch.sh: node '$name' died (exit $code); --keep-going: the rest of the team flies on, the sim holds its last command (stale) until its failsafe releases the hook (--failsafe-timeout; the team then re-plans without it)" >&2
        forget "$dead"
        [[ ${#PIDS[@]} -gt 0 ]] && continue
        break
    fi
    if [[ "$dead" == "$RECORD_PID" ]]; then
        echo "launch.sh: the recorder stopped unexpectedly (exit $code); see $LOGDIR/recorder.log" >&2
    else
        echo "launch.sh: node '$name' died unexpectedly (exit $code); see its log in $LOGDIR" >&2
    fi
    tail -n 15 "$LOGDIR"/*.log 2>/dev/null | grep -v '^$' | tail -n 20 >&2
    rc=1
    break
done
stop_all
[[ -f "$LOGDIR/summary.txt" ]] && cat "$LOGDIR/summary.txt"
[[ -n "$RECORD" ]] && echo "launch.sh: bag written to $RECORD"
exit $rc
