# Sourced by demo.sh and test.sh: go to the repository root, set up (if needed) and
# activate .venv and the colcon install space. Arguments go to setup.sh (--dev: the tools).
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh "$@"
set +u
# shellcheck disable=SC1091
source scripts/env.sh
set -u
