#!/usr/bin/env bash
# Imports the clips the command-line tool writes into Blender 3.4 (the bundled
# glTF 2.0 importer, run headless) and checks the hand against the CSV at
# every key (tests/blender_check.py).
#
# usage: bash tests/blender_test.sh PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR
#
# Fits SOURCE_DIR/samples/three-accents.wav onto each test character of
# SOURCE_DIR/tests/data/characters (*.glb, *.gltf, *.vrm) and onto intomo's
# own seated figure (no --character), and onto a variant of the Mage
# (Mixamo names, armature scaled by 0.01), each into CLIP.glb + CLIP.csv +
# CLIP.json in a fresh directory under BUILD_DIR, then runs
#   blender -b --factory-startup --python-exit-code 1 \
#     --python tests/blender_check.py -- CLIP.glb CLIP.csv CLIP.json
# on each. The directory is removed when everything passes and kept, for a
# look, when something fails.
#
# Exit status: 0 pass, 1 some check fails, 2 setup problem (blender missing).
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin blender "" "$@"
check="$src/tests/blender_check.py"
voice="$src/samples/three-accents.wav"
need_program blender "Debian package blender; scripts/install-deps"
echo "blender: $(blender --version 2>/dev/null | head -n 1)"

shopt -s nullglob
characters=("$src"/tests/data/characters/*.glb
            "$src"/tests/data/characters/*.gltf
            "$src"/tests/data/characters/*.vrm)
shopt -u nullglob
make_work "$build"

# run_one NAME [--character FILE]
run_one() {
  local name=$1 clip="$work/$1.glb" csv="$work/$1.csv" json="$work/$1.json"
  local log="$work/$1.blender.log"
  shift
  fit_clip "$cli" "$voice" "$clip" --csv "$csv" --report "$json" "$@" || return
  if [ ! -s "$csv" ] || [ ! -s "$json" ]; then
    bad "$name: intomo fit exited 0 but did not write $csv and $json"
    return
  fi
  # Blender's own chatter (its banner, the importer's progress) is dropped;
  # the check's lines start with the clip's name or "blender_check:".
  blender -b --factory-startup --python-exit-code 1 \
    --python "$check" -- "$clip" "$csv" "$json" >"$log" 2>&1
  local status=$?
  grep -F -e "$name.glb: " -e "blender_check: " -e Error -e Traceback "$log" | sed 's/^/  /'
  if [ "$status" -eq 0 ] && grep -qF "$name.glb: SKIP:" "$log"; then
    echo "SKIP $name (no hand joint)"
  elif [ "$status" -eq 0 ] && grep -qF "$name.glb: PASS:" "$log"; then
    ok "$name"
  else
    bad "$name: blender exited with status $status (log: $log)"
  fi
}

run_one figure
for file in "${characters[@]}"; do
  base=$(basename "$file")
  run_one "character-${base%.*}" --character "$file"
done
# A skinned character with animations of its own, Mixamo names and its
# armature scaled by 0.01 (tests/node/make_character_variants.mjs).
if command -v node >/dev/null 2>&1 && make_variants "$work/variants" --only mage-mixamo-scale0.01; then
  run_one variant-mage-mixamo-scale0.01 --character "$work/variants/mage-mixamo-scale0.01.glb"
else
  bad "variant-mage-mixamo-scale0.01: no variant (node, or tests/node/make_character_variants.mjs)"
fi
summary
