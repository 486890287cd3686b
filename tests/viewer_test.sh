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
. "$(dirname "$0")/lib.sh"
cli_test_begin viewer "[--require-rig]" "$@"
need_node "$src" three playwright-core
samples_of "$src"
make_work "$build"

# Writes one clip and its CSV; on success queues the pair for the viewer.
pairs=()
write_clip() {
  local sample=$1 clip=$2 csv=$3
  if ! fit_clip "$cli" "$sample" "$clip" --csv "$csv"; then
    return
  elif [ ! -s "$csv" ]; then
    bad "$clip: intomo fit exited 0 but did not write $csv"
  else
    pairs+=("$clip:$csv")
  fi
}

for sample in "${samples[@]}"; do
  name=$(basename "$sample" .wav)
  write_clip "$sample" "$work/$name.glb" "$work/$name.csv"
done
# One clip as .gltf + .bin: the external buffer must load too.
mkdir -p "$work/gltf" || exit 1
name=$(basename "${samples[-1]}" .wav)
write_clip "${samples[-1]}" "$work/gltf/$name.gltf" "$work/gltf/$name.csv"

status=0
if [ "${#pairs[@]}" -gt 0 ]; then
  # shellcheck disable=SC2086  # INTOMO_VIEWER_ARGS is split on purpose
  node "$src/tests/node/viewer_test.mjs" --build-dir "$build" "${options[@]}" ${INTOMO_VIEWER_ARGS:-} "${pairs[@]}"
  status=$?
fi
if [ "$failed" -ne 0 ]; then
  echo "viewer: $failed clip(s) not written"
  exit 1
fi
exit "$status"
