#!/usr/bin/env bash
# Plays the clips the command-line tool writes in three.js (GLTFLoader inside
# headless Chromium) and checks the motion against the trajectory CSV.
#
# usage: bash tests/viewer_test.sh PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR [--require-rig]
#
# For every SOURCE_DIR/samples/*.wav it writes NAME.glb + NAME.csv, and for the
# first sample also NAME.gltf (+ NAME.bin) with its own CSV, into a fresh
# directory under BUILD_DIR, then runs tests/node/viewer_test.mjs on them
# (screenshots go to BUILD_DIR/viewer/). Extra arguments (--require-rig: the
# arm rig must be there) are passed on to viewer_test.mjs; so is the
# environment variable INTOMO_VIEWER_ARGS, split on spaces. The directory is
# removed when everything passes and kept, for a look, when something fails.
#
# Exit status: 0 pass, 1 some check fails, 2 setup problem (chromium, node or
# the npm packages of tests/node missing).
set -u

if [ "$#" -lt 3 ]; then
  echo "usage: bash $0 PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR [--require-rig]" >&2
  exit 2
fi
cli=$1
source_dir=$2
build_dir=$3
shift 3
viewer="$source_dir/tests/node/viewer_test.mjs"
# shellcheck source=tests/fit_clip.sh
. "$source_dir/tests/fit_clip.sh" || exit 1

if [ ! -x "$cli" ]; then
  echo "viewer: $cli: no such executable" >&2
  exit 1
fi
if ! command -v node >/dev/null 2>&1; then
  echo "viewer: setup: node is not installed (Node.js runs tests/node/viewer_test.mjs)" >&2
  exit 2
fi
for pkg in three playwright-core; do
  if [ ! -f "$source_dir/tests/node/node_modules/$pkg/package.json" ]; then
    echo "viewer: setup: $source_dir/tests/node/node_modules/$pkg is missing;" \
         "run 'make deps' (or 'npm ci' in tests/node) first" >&2
    exit 2
  fi
done

shopt -s nullglob
samples=("$source_dir"/samples/*.wav)
shopt -u nullglob
if [ "${#samples[@]}" -eq 0 ]; then
  echo "viewer: no samples in $source_dir/samples/*.wav" >&2
  echo "viewer: 0 passed, 1 failed"
  exit 1
fi

mkdir -p "$build_dir" || exit 1
tmp=$(mktemp -d "$build_dir/viewer_test.XXXXXX") || exit 1

failed=0
pairs=()

# Writes one clip and its CSV; on success queues the pair for the viewer.
write_clip() {
  local sample=$1 clip=$2 csv=$3
  if ! fit_clip "$cli" "$sample" "$clip" --csv "$csv"; then
    failed=$((failed + 1))
  elif [ ! -s "$csv" ]; then
    echo "FAIL $clip: intomo fit exited 0 but did not write $csv"
    failed=$((failed + 1))
  else
    pairs+=("$clip:$csv")
  fi
}

for sample in "${samples[@]}"; do
  name=$(basename "$sample" .wav)
  write_clip "$sample" "$tmp/$name.glb" "$tmp/$name.csv"
done
# One clip as .gltf + .bin: the external buffer must load too.
mkdir -p "$tmp/gltf" || exit 1
name=$(basename "${samples[-1]}" .wav)
write_clip "${samples[-1]}" "$tmp/gltf/$name.gltf" "$tmp/gltf/$name.csv"

status=0
if [ "${#pairs[@]}" -gt 0 ]; then
  # shellcheck disable=SC2086  # INTOMO_VIEWER_ARGS is split on purpose
  node "$viewer" --build-dir "$build_dir" "$@" ${INTOMO_VIEWER_ARGS:-} "${pairs[@]}"
  status=$?
fi

if [ "$status" -eq 2 ]; then
  echo "viewer: setup problem (see above); clips kept in $tmp"
  exit 2
fi
if [ "$failed" -ne 0 ]; then
  echo "viewer: $failed clip(s) not written"
  echo "viewer: 0 passed, $failed failed"
fi
if [ "$failed" -ne 0 ] || [ "$status" -ne 0 ]; then
  echo "viewer: clips kept in $tmp"
  exit 1
fi
rm -rf -- "$tmp"
exit 0
