#!/usr/bin/env bash
# Runs the Khronos glTF-Validator over the clips the command-line tool writes.
#
# usage: bash tests/gltf_validator_test.sh PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR
#
# For every SOURCE_DIR/samples/*.wav it writes NAME.glb and NAME.gltf (+
# NAME.bin), with the arm rig and without (--rig none), into a fresh directory under BUILD_DIR, then validates each file
# with tests/node/validate.mjs (0 errors, 0 warnings, 0 infos, and an animation
# "Reach" on node "Hand"). The directory is removed when everything passes and
# kept, for a look, when something fails.
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin gltf_validator "" "$@"
need_node "$src" gltf-validator
samples_of "$src"
make_work "$build"

# Writes one clip and validates it.
check_clip() {
  local sample=$1 clip=$2
  shift 2
  if ! fit_clip "$cli" "$sample" "$clip" "$@"; then
    return
  elif node "$src/tests/node/validate.mjs" "$clip"; then
    ok
  else
    bad "$clip: see the validator's messages above"
  fi
}

for sample in "${samples[@]}"; do
  name=$(basename "$sample" .wav)
  check_clip "$sample" "$work/$name.glb"
  check_clip "$sample" "$work/$name.gltf"
  check_clip "$sample" "$work/$name-norig.glb" --rig none
  check_clip "$sample" "$work/$name-norig.gltf" --rig none
done
summary
