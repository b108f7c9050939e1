#!/usr/bin/env bash
# Bootstrap the environment and build the workspace. Idempotent: a second run with nothing
# changed takes seconds. Shared by every script (launch.sh, test.sh, ...).
#
#   scripts/setup.sh            set up (if needed) and build (if src/ changed)
#   scripts/setup.sh --help
#
# Where /opt/ros/jazzy exists, it is used (with a venv on top, --system-site-packages, for the few
# PyPI extras). Otherwise a venv .venv on Python 3.11 gets the ROS 2 Jazzy wheels from PyPI,
# pinned by requirements.lock.txt. Then ros2_ws is built with colcon --symlink-install.
#
# Environment:
#   CPF_PYTHON     the Python 3.11 interpreter to create the venv with (default: python3.11)
#   CPF_FORCE_VENV=1   use the PyPI wheels even where /opt/ros/jazzy exists
#   CPF_ROS_DISTRO_DIR (default /opt/ros/jazzy)
set -euo pipefail

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
    sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
    exit 0
fi

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="$ROOT/ros2_ws"
STAMPS="$VENV/.cpf-stamps"
ROS_DIR="${CPF_ROS_DISTRO_DIR:-/opt/ros/jazzy}"

log() { printf '[setup] %s\n' "$*" >&2; }
fail() { printf '[setup] ERROR (%s): %s\n' "$1" "$2" >&2; exit 1; }

# Serialise concurrent runs (several scripts or tests may call this at once).
mkdir -p "$ROOT/.cache"
exec 9>"$ROOT/.cache/setup.lock"
if ! flock -w 1800 9; then fail "lock" "another setup.sh has held $ROOT/.cache/setup.lock for 30 min"; fi

hash_files() { cat "$@" 2>/dev/null | sha256sum | cut -d' ' -f1; }

if [[ -f "$ROS_DIR/setup.bash" && "${CPF_FORCE_VENV:-0}" != 1 ]]; then
    MODE=system
else
    MODE=wheels
fi

# ---------------------------------------------------------------- step 1: the Python environment
want_env="$MODE:$(hash_files "$ROOT/requirements.txt" "$ROOT/requirements-extra.txt" "$ROOT/requirements.lock.txt" "$0")"
have_env="$(cat "$STAMPS/env" 2>/dev/null || true)"
if [[ "$want_env" != "$have_env" ]]; then
    if [[ "$MODE" == system ]]; then
        log "using $ROS_DIR; creating $VENV (system site packages) for the PyPI extras"
        # shellcheck disable=SC1091
        set +u; source "$ROS_DIR/setup.bash"; set -u
        python3 -m venv --system-site-packages "$VENV" || fail "venv" "python3 -m venv failed (apt install python3-venv?)"
        # numpy/scipy/yaml come with ROS (Debian/Ubuntu packages); only install what is missing,
        # pinned as requirements.lock.txt but for numpy and scipy (the system's stay).
        "$VENV/bin/python" - <<'EOF' || { grep -v -E '^(numpy|scipy)==' "$ROOT/requirements.lock.txt" >"$ROOT/.cache/constraints-system.txt"; "$VENV/bin/pip" install -q -c "$ROOT/.cache/constraints-system.txt" numba rosbags matplotlib pytest pytest-xdist dask distributed; } || fail "pip" "installing the extras failed"
import importlib, sys
missing = [m for m in ("numpy", "scipy", "numba", "yaml", "rosbags", "matplotlib", "pytest", "xdist", "dask", "distributed") if importlib.util.find_spec(m) is None]
sys.exit(1 if missing else 0)
EOF
    else
        PY="${CPF_PYTHON:-}"
        if [[ -z "$PY" ]]; then
            for c in python3.11 python3; do
                if command -v "$c" >/dev/null && "$c" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then PY="$c"; break; fi
            done
        fi
        [[ -n "$PY" ]] || fail "python" "no Python 3.11 found: the ROS 2 Jazzy wheels are cp311. Install python3.11 or set CPF_PYTHON."
        "$PY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || fail "python" "$PY is not Python 3.11"
        if [[ ! -x "$VENV/bin/python" ]]; then
            log "creating $VENV with $PY"
            "$PY" -m venv "$VENV" || fail "venv" "$PY -m venv $VENV failed"
        fi
        log "installing the ROS 2 Jazzy wheels and tools into $VENV (first time: a few minutes, ~600 MB)"
        if ! "$VENV/bin/pip" install --disable-pip-version-check -q -r "$ROOT/requirements.txt" -c "$ROOT/requirements.lock.txt" >"$ROOT/.cache/pip.log" 2>&1; then
            tail -n 30 "$ROOT/.cache/pip.log" >&2
            fail "pip" "pip install failed; full log in .cache/pip.log"
        fi
        # The wheels' CMake configs name paths of the machine that built them; point them at this venv.
        log "fixing the wheels' CMake include paths"
        "$VENV/bin/python" - "$VENV" <<'EOF' || fail "cmake-fixup" "rewriting the wheels' CMake files failed"
import os, sys, sysconfig
import numpy
venv = sys.argv[1]
subst = {
    "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include": numpy.get_include(),
    "/opt/python/cp311-cp311/include/python3.11": sysconfig.get_paths()["include"],
}
n = 0
for d, _, files in os.walk(os.path.join(venv, "share")):
    for f in files:
        if not (f.endswith(".cmake") or f == "CMakeLists.txt"):
            continue
        p = os.path.join(d, f)
        try:
            s = open(p, encoding="utf-8").read()
        except (UnicodeDecodeError, OSError):
            continue
        t = s
        for a, b in subst.items():
            t = t.replace(a, b)
        if t != s:
            open(p, "w", encoding="utf-8").write(t)
            n += 1
print(f"[setup] rewrote {n} CMake files", file=sys.stderr)
EOF
        "$VENV/bin/python" -c 'import rclpy, rosbags, numpy, scipy, numba, yaml' 2>"$ROOT/.cache/import.log" \
            || { cat "$ROOT/.cache/import.log" >&2; fail "import" "the venv does not import rclpy/rosbags/numpy/scipy/numba/yaml"; }
    fi
    mkdir -p "$STAMPS"
    echo "$want_env" >"$STAMPS/env"
    rm -f "$WS/install/.cpf-build-stamp"
fi

# ---------------------------------------------------------------- step 2: colcon build
src_hash() {
    (cd "$WS/src" && find . -type f ! -path '*/__pycache__/*' ! -name '*.pyc' ! -path '*/.pytest_cache/*' -print0 \
        | sort -z | xargs -0 sha256sum) | sha256sum | cut -d' ' -f1
}
want_build="$(src_hash)"
# the build's stamp lives with the build (several checkouts may share one venv)
BUILD_STAMP="$WS/install/.cpf-build-stamp"
if [[ "$want_build" != "$(cat "$BUILD_STAMP" 2>/dev/null || true)" || ! -f "$WS/install/setup.bash" ]]; then
    log "building $WS with colcon (log: .cache/colcon.log)"
    set +u
    if [[ "$MODE" == system ]]; then
        # shellcheck disable=SC1091
        source "$ROS_DIR/setup.bash"
        # shellcheck disable=SC1091
        source "$VENV/bin/activate"
        prefix_env=()
    else
        # shellcheck disable=SC1091
        source "$VENV/bin/activate"
        prefix_env=(CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV")
    fi
    set -u
    if ! (cd "$WS" && env "${prefix_env[@]}" colcon build --symlink-install \
            --event-handlers console_cohesion- summary- \
            --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$(command -v python3)" \
            >"$ROOT/.cache/colcon.log" 2>&1); then
        grep -E -B2 -A12 'Error|error:|Failed' "$ROOT/.cache/colcon.log" | tail -n 60 >&2 || tail -n 40 "$ROOT/.cache/colcon.log" >&2
        fail "colcon" "colcon build failed; full log in .cache/colcon.log"
    fi
    echo "$want_build" >"$BUILD_STAMP"
    log "build done"
fi

# ---------------------------------------------------------------- step 3: the compiled kernels
# cpf_sim.kernels (the physics') and cpf_core.level_kernel (the level formation's; numba) are
# compiled at their first import and cached beside their sources; numba's
# cache is keyed on the file's time and size, so it is compiled here whenever those changed, and
# no node or test pays the compilation (about 4 s) later. A failure leaves no stamp.
KERNELS=("$WS/src/cpf_sim/cpf_sim/kernels.py" "$WS/src/cpf_core/cpf_core/level_kernel.py")
KERNEL_STAMP="$WS/install/.cpf-kernels-stamp"
want_kernels="$(stat -c '%Y %s' "${KERNELS[@]}" | tr '\n' ' ')"
if [[ "$want_kernels" != "$(cat "$KERNEL_STAMP" 2>/dev/null || true)" ]]; then
    log "compiling the kernels (numba)"
    if ! (set +u; source "$WS/install/setup.bash" >/dev/null 2>&1; "$VENV/bin/python" -c 'import cpf_sim.kernels, cpf_core.level_kernel') \
            >"$ROOT/.cache/kernels.log" 2>&1; then
        cat "$ROOT/.cache/kernels.log" >&2
        fail "kernels" "compiling cpf_sim.kernels or cpf_core.level_kernel failed; full log in .cache/kernels.log"
    fi
    echo "$want_kernels" >"$KERNEL_STAMP"
fi
echo "$MODE" >"$STAMPS/mode"
