#!/usr/bin/env bash
# The main job: set up (if needed), then run thickwrap_node beside abduction_source for a
# few abduction cycles with the default config, and leave a Rerun recording.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/prepare.sh"
mkdir -p out
RRD="$PWD/out/deltoid_demo.rrd"
CYCLES=${CYCLES:-3}
rm -f "$RRD"
LIB=install/thickwrap_ros/lib/thickwrap_ros
"$LIB/thickwrap_node" --ros-args --params-file config/deltoid.yaml -p rrd_path:="$RRD" &
NODE=$!
trap 'kill -INT $NODE 2>/dev/null || true' EXIT
sleep 2
"$LIB/abduction_source" --ros-args -p cycles:="$CYCLES".0 -p frequency_hz:=0.5 -p rate_hz:=100.0
sleep 1
kill -INT $NODE
wait $NODE || true
trap - EXIT
echo
echo "Rerun recording: $RRD"
echo "Open it with:    rerun $RRD    (inside: source scripts/env.sh)"
