#!/usr/bin/env bash
# Create .venv with ROS 2 Jazzy (from the Python registry), rerun-sdk and the solver's
# dependencies, build the interface package and thickwrap_ros with colcon into install/, and
# compile the solver kernels for the installed tree (numba's cache).
# Idempotent: a second run only rebuilds, and compiles only what changed.
#   bash scripts/setup.sh          runtime and build requirements (what the demo needs)
#   bash scripts/setup.sh --dev    and the test, linter and benchmark tools (scripts/test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PY=${PYTHON:-python3}
DEV=0
for arg in "$@"; do
  case "$arg" in
    --dev) DEV=1 ;;
    *) echo "[setup] unknown argument $arg (expected --dev)" >&2; exit 2 ;;
  esac
done

if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$PY" -m venv .venv
fi
# shellcheck disable=SC1091
source .venv/bin/activate

# install one group of requirements (every version pinned by constraints.txt) when its files
# changed since the last install of that group
install_group() {  # stamp file, requirement files...
  local stamp=$1 stale=0 r
  shift
  for r in "$@" constraints.txt; do [ "$stamp" -nt "$r" ] || stale=1; done
  [ "$stale" = 1 ] || return 0
  local args=()
  for r in "$@"; do args+=(-r "$r"); done
  python -m pip install -q -c constraints.txt "${args[@]}"
  touch "$stamp"
}
echo "[setup] ROS 2 Jazzy wheels and the runtime and build requirements (constraints.txt)"
install_group .venv/.deps-installed requirements.txt requirements-build.txt
if [ "$DEV" = 1 ]; then
  echo "[setup] test, linter and benchmark tools (requirements-dev.txt)"
  install_group .venv/.dev-installed requirements-dev.txt
fi

# The message packages' exported CMake targets name include directories from the
# machine that built the wheels; point them at this interpreter's own.
PY_INC=$(python -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
NP_INC=$(python -c 'import numpy; print(numpy.get_include())')
for f in $(grep -rl --include='*.cmake' -e '/opt/python/cp311-cp311' .venv/share 2>/dev/null || true); do
  sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#${PY_INC}#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${NP_INC}#g" "$f"
done

export CMAKE_PREFIX_PATH="$ROOT/.venv"
export AMENT_PREFIX_PATH="$ROOT/.venv"
echo "[setup] colcon build (msg_defs/thickwrap_msgs, thickwrap_ros)"
mkdir -p log
BUILD_LOG="$ROOT/log/setup-colcon.log"
if ! colcon build --base-paths msg_defs . --build-base build --install-base install \
    --event-handlers console_direct- \
    --cmake-args -DPython3_EXECUTABLE="$ROOT/.venv/bin/python" -DBUILD_TESTING=OFF \
    >"$BUILD_LOG" 2>&1; then
  echo "[setup] colcon build failed; the last 40 lines of $BUILD_LOG:" >&2
  tail -n 40 "$BUILD_LOG" >&2
  exit 1
fi
# numba caches each kernel beside the module it was compiled from: compile for the installed
# tree, which the executables import from (a neutral working directory, so that Python does
# not take the source tree from the current directory instead)
(
  set +u
  # shellcheck disable=SC1091
  source "$ROOT/install/setup.bash"
  cd "$ROOT/log"
  python -m thickwrap_ros compile 2>&1 | sed 's/^/[setup] /'
  exit "${PIPESTATUS[0]}"
)
echo "[setup] done: source scripts/env.sh for a shell with .venv and install/ active"
