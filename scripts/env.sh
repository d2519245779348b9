# Source this file (bash): activates .venv and the colcon install space.
_tw_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$_tw_root/.venv/bin/activate"
export AMENT_PREFIX_PATH="$_tw_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
set +u
# shellcheck disable=SC1091
source "$_tw_root/install/setup.bash"
unset _tw_root
