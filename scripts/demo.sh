#!/usr/bin/env bash
# The main job: set up (if needed), then run thickwrap_node with the shoulder preset
# (config/shoulder.yaml: the middle deltoid and the supraspinatus) beside abduction_source for
# a few abduction cycles, each muscle excited, and check the Rerun recording it leaves.
#
# The source starts once the node has subscribed to joint_states (at most WAIT_S seconds;
# a first start after an install may first compile the solver kernels). When the node has
# stopped, the recording is read back: every JointState the source published must be in it,
# answered OK for every muscle. It prints `recorded N of M samples (T s of motion): PATH`
# and exits 1 with the reason on any shortfall, a missing file or a node that failed.
#
#   OUT_DIR    where the recording goes (default: out/ of the repository; a relative path
#              is taken from the directory the script is started in)
#   CYCLES     abduction cycles (default 3)
#   WAIT_S     longest wait for the node to subscribe [s] (default 600)
#   NODE_ARGS  more arguments for the node's --ros-args, e.g. "-p middle_deltoid.bmax:=0.02"
#   CONFIG     the model file (default config/shoulder.yaml; e.g. config/shoulder_3d.yaml, the
#              3-D preset); the recording is <its name>_demo.rrd
set -euo pipefail
CALLER_DIR=$PWD
set --
# shellcheck disable=SC1091
source "$(dirname "$0")/prepare.sh"
OUT_DIR=${OUT_DIR:-$PWD/out}
case "$OUT_DIR" in
  /*) ;;
  *) OUT_DIR="$CALLER_DIR/$OUT_DIR" ;;
esac
mkdir -p "$OUT_DIR"
CONFIG=${CONFIG:-config/shoulder.yaml}
case "$CONFIG" in
  /*) ;;
  *) [ -f "$CONFIG" ] || CONFIG="$CALLER_DIR/$CONFIG" ;;
esac
[ -f "$CONFIG" ] || { echo "demo: no model file $CONFIG" >&2; exit 2; }
RRD="$OUT_DIR/$(basename "$CONFIG" .yaml)_demo.rrd"
CYCLES=${CYCLES:-3}
WAIT_S=${WAIT_S:-600}
read -r -a EXTRA <<<"${NODE_ARGS:-}"
rm -f "$RRD"
LOGS=$(mktemp -d)
LIB=install/thickwrap_ros/lib/thickwrap_ros
NODE='' SOURCE=''
cleanup() {
  for pid in $SOURCE $NODE; do kill -INT "$pid" 2>/dev/null || true; done
  rm -rf "$LOGS"
}
trap cleanup EXIT
fail() {
  echo "demo: $*" >&2
  exit 1
}

"$LIB/thickwrap_node" --ros-args --params-file "$CONFIG" -p rrd_path:="$RRD" \
  "${EXTRA[@]}" > >(tee "$LOGS/node.log") 2>&1 &
NODE=$!
"$LIB/abduction_source" --ros-args -p cycles:="$CYCLES".0 -p frequency_hz:=0.5 \
  -p rate_hz:=100.0 -p wait_for_subscriber_s:="$WAIT_S".0 -p require_subscriber:=true \
  > >(tee "$LOGS/source.log") 2>&1 &
SOURCE=$!
while kill -0 "$SOURCE" 2>/dev/null; do
  if ! kill -0 "$NODE" 2>/dev/null; then
    rc=0
    wait "$NODE" || rc=$?
    NODE=''
    fail "thickwrap_node exited with code $rc before the motion ended (its output is above)"
  fi
  sleep 0.5
done
rc=0
wait "$SOURCE" || rc=$?
SOURCE=''
[ "$rc" = 0 ] || fail "abduction_source exited with code $rc (its output is above)"
sleep 2  # the last samples reach the node
kill -INT "$NODE"
rc=0
wait "$NODE" || rc=$?
NODE=''
[ "$rc" = 0 ] || fail "thickwrap_node exited with code $rc (its output is above)"
PUBLISHED=$(sed -n 's/.*published \([0-9]*\) JointState messages.*/\1/p' "$LOGS/source.log" \
  | tail -n 1)
[ -n "$PUBLISHED" ] || fail "abduction_source did not say how many samples it published"
echo
python -m thickwrap_ros inspect "$RRD" --expect "$PUBLISHED" || exit 1
echo "Open it with: rerun $RRD    (inside: source scripts/env.sh)"
