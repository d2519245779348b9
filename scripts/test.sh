#!/usr/bin/env bash
# The test command: set up (if needed), then run the whole test suite.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/prepare.sh"
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-71}
set +e
python -m pytest -q test "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "no tests were collected" >&2
  exit 1
fi
exit "$rc"
