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

if [ "$#" -ne 3 ]; then
  echo "usage: bash $0 PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR" >&2
  exit 2
fi
cli=$1
source_dir=$2
build_dir=$3
validate="$source_dir/tests/node/validate.mjs"
# shellcheck source=tests/fit_clip.sh
. "$source_dir/tests/fit_clip.sh" || exit 1

if [ ! -x "$cli" ]; then
  echo "gltf_validator: $cli: no such executable" >&2
  exit 1
fi
if ! command -v node >/dev/null 2>&1; then
  echo "gltf_validator: node is not installed (Node.js 20 runs the Khronos validator)" >&2
  exit 1
fi
if [ ! -f "$source_dir/tests/node/node_modules/gltf-validator/package.json" ]; then
  echo "gltf_validator: $source_dir/tests/node/node_modules/gltf-validator is missing;" \
       "run 'make deps' (or 'npm ci' in tests/node) first" >&2
  exit 1
fi

shopt -s nullglob
samples=("$source_dir"/samples/*.wav)
shopt -u nullglob
if [ "${#samples[@]}" -eq 0 ]; then
  echo "gltf_validator: no samples in $source_dir/samples/*.wav" >&2
  echo "gltf_validator: 0 passed, 0 failed"
  exit 1
fi

mkdir -p "$build_dir" || exit 1
tmp=$(mktemp -d "$build_dir/gltf_validator.XXXXXX") || exit 1

passed=0
failed=0
to_validate=()

# Writes one clip; on success queues it for the validator.
write_clip() {
  local sample=$1 clip=$2
  shift 2
  if fit_clip "$cli" "$sample" "$clip" "$@"; then
    to_validate+=("$clip")
  else
    failed=$((failed + 1))
  fi
}

for sample in "${samples[@]}"; do
  name=$(basename "$sample" .wav)
  write_clip "$sample" "$tmp/$name.glb"
  write_clip "$sample" "$tmp/$name.gltf"
  write_clip "$sample" "$tmp/$name-norig.glb" --rig none
  write_clip "$sample" "$tmp/$name-norig.gltf" --rig none
done

for clip in "${to_validate[@]}"; do
  if node "$validate" "$clip"; then
    passed=$((passed + 1))
  else
    echo "FAIL $clip: see the validator's messages above"
    failed=$((failed + 1))
  fi
done

echo "gltf_validator: $passed passed, $failed failed"
if [ "$failed" -ne 0 ]; then
  echo "gltf_validator: clips kept in $tmp"
  exit 1
fi
rm -rf -- "$tmp"
exit 0
