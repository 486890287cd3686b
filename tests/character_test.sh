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

if [ "$#" -lt 3 ]; then
  echo "usage: bash $0 PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR [options]" >&2
  exit 2
fi
cli=$1
source_dir=$2
build_dir=$3
shift 3
node_dir="$source_dir/tests/node"
voice="$source_dir/samples/three-accents.wav"

if [ ! -x "$cli" ]; then
  echo "character: $cli: no such executable" >&2
  exit 1
fi
if ! command -v node >/dev/null 2>&1; then
  echo "character: setup: node is not installed" >&2
  exit 2
fi
for pkg in three playwright-core gltf-validator; do
  if [ ! -f "$node_dir/node_modules/$pkg/package.json" ]; then
    echo "character: setup: $node_dir/node_modules/$pkg is missing;" \
         "run 'make deps' (or 'npm ci' in tests/node) first" >&2
    exit 2
  fi
done
if [ ! -f "$voice" ]; then
  echo "character: no voice $voice" >&2
  echo "character: 0 passed, 1 failed"
  exit 1
fi

mkdir -p "$build_dir" || exit 1
tmp=$(mktemp -d "$build_dir/character_test.XXXXXX") || exit 1

if ! node "$node_dir/make_character_variants.mjs" "$tmp/variants"; then
  echo "character: the variants are not all valid; kept in $tmp"
  echo "character: 0 passed, 1 failed"
  exit 1
fi

node "$node_dir/character_test.mjs" --intomo "$cli" --voice "$voice" \
  --manifest "$tmp/variants/variants.json" --work "$tmp/clips" --build-dir "$build_dir" "$@"
status=$?
if [ "$status" -eq 2 ]; then
  echo "character: setup problem (see above); files kept in $tmp"
  exit 2
fi
if [ "$status" -ne 0 ]; then
  echo "character: files kept in $tmp"
  exit 1
fi
rm -rf -- "$tmp"
exit 0
