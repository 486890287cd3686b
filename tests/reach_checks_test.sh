#!/usr/bin/env bash
# The acceptance checks of issue 20 (docs/reach-checks.md) on intomo's clips:
# every test character (tests/data/characters), every variant of them
# (tests/node/make_character_variants.mjs: naming conventions, game-pack
# helpers and sockets, scaled armatures, left arms, palm joints, no clavicle,
# a rest pose that differs from the bind pose) and the built-in figure, each
# played in three.js (node) with the reach animation alone.
#
# usage: bash tests/reach_checks_test.sh PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR [reach_checks_all.mjs options]
#
# Fits SOURCE_DIR/samples/three-accents.wav onto each, runs the checks, and
# prints one line per check and clip and a table of the worst values
# (also written to BUILD_DIR/reach_checks.md). The work directory under
# BUILD_DIR is removed when everything passes and kept when something fails.
#
# Exit status: 0 pass, 1 some check fails, 2 setup problem.
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin reach_checks "[reach_checks_all.mjs options]" "$@"
voice="$src/samples/three-accents.wav"
need_node "$src" three gltf-validator
[ -f "$voice" ] || setup_failure "no voice $voice"
make_work "$build"

make_variants "$work/variants" || exit 1
node "$src/tests/node/reach_checks_all.mjs" --intomo "$cli" --voice "$voice" \
  --manifest "$work/variants/reach_variants.json" --work "$work/clips" \
  --markdown "$build/reach_checks.md" "${options[@]}"
status=$?
[ "$status" -eq 0 ] || echo "reach_checks: the table: $build/reach_checks.md"
exit "$status"
