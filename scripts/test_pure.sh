#!/usr/bin/env bash
# The pure tier: the solver's and the model's tests in a venv with numpy, scipy, PyYAML and
# pytest only (no numba, no ROS, no Rerun, no matplotlib), from the source tree.
#   bash scripts/test_pure.sh [pytest args]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
VENV=.venv-pure
if [ ! -x "$VENV/bin/python" ]; then
  echo "[pure] creating $VENV (numpy, scipy, PyYAML, pytest)"
  "$PY" -m venv "$VENV"
fi
if [ ! "$VENV/.installed" -nt constraints.txt ]; then
  "$VENV/bin/python" -m pip install -q -c constraints.txt numpy scipy pyyaml pytest
  touch "$VENV/.installed"
fi
set +e
PYTHONPATH=$PWD "$VENV/bin/python" -m pytest -q -p no:cacheprovider test/solver test/model "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "[pure] no tests were collected" >&2
  exit 1
fi
exit "$rc"
