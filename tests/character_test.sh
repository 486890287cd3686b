#!/usr/bin/env bash
# Poses the test characters (tests/data/characters) and their variants with
# `intomo fit --character` and checks each result with the Khronos validator
# and in three.js (GLTFLoader inside headless Chromium).
#
# usage: bash tests/character_test.sh PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR [character_test.mjs options]
#
# Writes the variants (tests/node/make_character_variants.mjs, validated
# against their base characters) into a fresh directory under BUILD_DIR, then
# runs tests/node/character_test.mjs on them with SOURCE_DIR/samples/
# three-accents.wav as the voice; screenshots of the base characters mid-reach
# go to BUILD_DIR/character/. The directory is removed when everything passes
# and kept, for a look, when something fails.
#
# Exit status: 0 pass, 1 some check fails, 2 setup problem (chromium, node or
# the npm packages of tests/node missing).
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin character "[character_test.mjs options]" "$@"
voice="$src/samples/three-accents.wav"
need_node "$src" three playwright-core gltf-validator
[ -f "$voice" ] || setup_failure "no voice $voice"
make_work "$build"

make_variants "$work/variants" || exit 1
node "$src/tests/node/character_test.mjs" --intomo "$cli" --voice "$voice" \
  --manifest "$work/variants/variants.json" --work "$work/clips" --build-dir "$build" "${options[@]}"
