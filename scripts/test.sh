#!/usr/bin/env bash
# The test command: set up (if needed), then run the whole test suite; without arguments
# also the pure tier (test/solver and test/model in a venv of numpy, scipy and PyYAML only,
# scripts/test_pure.sh).
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/prepare.sh" --dev
# the optional OpenSim API, for the target command's test (demo.sh does not install it);
# again only when requirements-opensim.txt or constraints.txt changed since the last install
if [ ! .venv/.opensim-installed -nt requirements-opensim.txt ] \
    || [ ! .venv/.opensim-installed -nt constraints.txt ]; then
  echo "[test] installing opensim (requirements-opensim.txt, pinned by constraints.txt)"
  python -m pip install -q -c constraints.txt -r requirements-opensim.txt
  touch .venv/.opensim-installed
fi
# chromium, for the screenshot tool's test (test/review/test_screenshot.py), from the system's
# package manager when it is missing
if ! command -v chromium >/dev/null 2>&1; then
  echo "[test] installing chromium (apt-get)"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium
fi
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-71}
# the whole suite, unless the arguments name test files or folders of their own
where=(test)
for a in "$@"; do
  [ -e "${a%%::*}" ] && where=()
done
set +e
python -m pytest -q "${where[@]}" "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "no tests were collected" >&2
  exit 1
fi
if [ "$#" -eq 0 ] && [ "$rc" -eq 0 ]; then
  echo "[test] the pure tier, without numba, ROS or Rerun (scripts/test_pure.sh)"
  bash scripts/test_pure.sh || rc=$?
fi
exit "$rc"
