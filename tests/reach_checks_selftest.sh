#!/usr/bin/env bash
# Tests the reach checks themselves (tests/node/reach_checks.mjs), without
# intomo: on each of four test characters (skinned without fingers, meshes
# under joints with fingers, a bare skeleton, a skinned A-pose figure) a
# reference reach made by tests/node/make_reach_clips.mjs must pass every
# check, and each deliberately bad clip (the hand through the torso, the
# elbow tucked or locked straight, the fingers up, the wrist bent 90 deg,
# the other arm in the rest pose, the head turned away or still, the arm
# starting from the rest pose, a 30 deg jump) must fail the check it breaks.
#
# usage: bash tests/reach_checks_selftest.sh SOURCE_DIR BUILD_DIR
#
# Exit status: 0 every clip judged as expected, 1 not, 2 setup problem.
set -u
. "$(dirname "$0")/lib.sh"
test_begin reach_checks_selftest 2 2 "SOURCE_DIR BUILD_DIR" "$@"
source_dir=$1 build_dir=$2
node_dir="$source_dir/tests/node"
need_node "$source_dir" three
make_work "$build_dir"
if ! node "$node_dir/make_reach_clips.mjs" "$work"; then
  echo "reach_checks_selftest: could not make the clips"
  exit 1
fi
node "$node_dir/reach_checks_selftest.mjs" "$work/clips.json"
