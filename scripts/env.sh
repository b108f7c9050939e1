# Source this (bash) to enter the project's environment: the venv or /opt/ros/jazzy, plus the
# workspace overlay. It does not build; run scripts/setup.sh first (every script does).
#   source scripts/env.sh
_cpf_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_cpf_mode="$(cat "$_cpf_root/.venv/.cpf-stamps/mode" 2>/dev/null || echo wheels)"
if [[ "$_cpf_mode" == system && -f "${CPF_ROS_DISTRO_DIR:-/opt/ros/jazzy}/setup.bash" ]]; then
    # shellcheck disable=SC1091
    source "${CPF_ROS_DISTRO_DIR:-/opt/ros/jazzy}/setup.bash"
fi
if [[ -f "$_cpf_root/.venv/bin/activate" ]]; then
    # shellcheck disable=SC1091
    VIRTUAL_ENV_DISABLE_PROMPT=1 source "$_cpf_root/.venv/bin/activate"
    if [[ "$_cpf_mode" != system ]]; then
        export AMENT_PREFIX_PATH="$_cpf_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    fi
fi
if [[ -f "$_cpf_root/ros2_ws/install/setup.bash" ]]; then
    # shellcheck disable=SC1091
    source "$_cpf_root/ros2_ws/install/setup.bash" 2>/dev/null
    # the tools' console scripts (plot, record, monitor, ...) as commands; appended, so that a
    # system command of the same name wins
    export PATH="$PATH:$_cpf_root/ros2_ws/install/cpf_tools/lib/cpf_tools"
fi
# Keep DDS on this machine unless the user chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Fast DDS: the project's profile (config/fastdds.xml: a reliable writer's heartbeat every 0.5 s,
# not 3 s, so that a node's last messages are acknowledged at once), unless the user has one.
if [[ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}${FASTDDS_DEFAULT_PROFILES_FILE:-}" ]]; then
    export FASTRTPS_DEFAULT_PROFILES_FILE="$_cpf_root/config/fastdds.xml"
fi
export CPF_ROOT="$_cpf_root"
unset _cpf_root _cpf_mode
