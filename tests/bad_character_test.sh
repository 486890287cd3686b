#!/usr/bin/env bash
# Bad character files through the CLI (fit --character): each case exits 1
# with exactly one line on standard error, starting "intomo: ", that names
# the character file (or the option) and the reason, and leaves no output
# file. The files come from make_bad_inputs (char-*).
# usage: bad_character_test.sh INTOMO MAKE_BAD_INPUTS SOURCE_DIR BUILD_DIR
set -u
REFUSAL_TIMEOUT_S=120
. "$(dirname "$0")/refusal.sh"
refusal_setup bad_character "$1" "$4" "$2"
wav=$3/samples/one-accent.wav
# Beside the characters' folder: what ../secret.bin would reach.
printf 'SECRET' > "$work/secret.bin"

# refuses DESCRIPTION PATTERN NAMED -- ARGS... (tests/refusal.sh): exit 1,
# exactly one stderr line starting "intomo: " containing NAMED and matching
# PATTERN, nothing in $work/out.
# character_refused DESCRIPTION PATTERN FILE [OPTIONS...]
character_refused() {
  local what=$1 pattern=$2 file=$3
  shift 3
  refuses "$what" "$pattern" "$file" -- fit "$wav" --character "$file" -o "$work/out/clip.glb" \
    --report "$work/out/fit.json" "$@"
}

# The good arm the broken ones are made from loads and poses (else the
# refusals below would prove nothing).
rm -rf "$work/out" && mkdir "$work/out"
if "$cli" fit "$wav" --character "$in/char-arm.gltf" -o "$work/out/clip.glb" -q 2>"$work/stderr" &&
  [ -s "$work/out/clip.glb" ]; then ok
else bad "the good arm (char-arm.gltf) did not give a clip: $(cat "$work/stderr")"; fi
if "$cli" fit "$wav" --character "$in/char-arm.glb" -o "$work/out/clip.glb" -q 2>"$work/stderr" &&
  [ -s "$work/out/clip.glb" ]; then ok
else bad "the good arm (char-arm.glb) did not give a clip: $(cat "$work/stderr")"; fi

character_refused "not glTF at all" "not glTF" "$in/char-not-gltf.glb"
character_refused "a truncated GLB" "truncated" "$in/char-truncated.glb"
character_refused "a GLB header of length 0" "shorter than its headers" "$in/char-zero-length.glb"
character_refused "JSON that is not glTF 2.0" "not glTF 2\.0" "$in/char-gltf1.gltf"
character_refused "no skin and no arm" "no right arm found" "$in/char-no-arm.gltf"
character_refused "a chain of two joints" "no right arm found" "$in/char-two-joints.gltf"
character_refused "a forearm joint on the upper arm's" "no length" "$in/char-zero-bone.gltf"
character_refused "--arm-bones naming one joint twice" "one-bone arm" "$in/char-arm.gltf" \
  --arm-bones UpperArm.R,UpperArm.R
character_refused "a node that is its own ancestor" "own ancestor" "$in/char-cycle.gltf"
character_refused "a node with two parents" "two parents" "$in/char-two-parents.gltf"
character_refused "200000 nodes" "more than 100000 nodes" "$in/char-huge.gltf"
SECONDS=0
character_refused "a chain of 100000 nodes" "no right arm found" "$in/char-chain.gltf"
character_refused "a star of 100000 joints" "no right arm found" "$in/char-star.gltf"
if [ "$SECONDS" -le 60 ]; then ok; else bad "the chain and the star took $SECONDS s (more than 60)"; fi
character_refused "a buffer URI ../secret.bin" "leaves the file's folder" "$in/char-parent-uri.gltf"
character_refused "a buffer URI /etc/passwd" "leaves the file's folder" "$in/char-absolute-uri.gltf"
# A link inside the folder that leads out of it, and an image beside the
# folder: refused, not read, not copied into the clip.
sed 's|"uri": *"[^"]*"|"uri":"link.bin"|' "$in/char-parent-uri.gltf" > "$in/char-link-uri.gltf"
ln -sf "$work/secret.bin" "$in/link.bin"
character_refused "a buffer URI through a link out of the folder" "leads out of the file's folder" \
  "$in/char-link-uri.gltf"
node -e 'const fs = require("fs"); const j = JSON.parse(fs.readFileSync(process.argv[1]));
  j.images = [{uri: "../outside.png"}]; fs.writeFileSync(process.argv[2], JSON.stringify(j));' \
  "$in/char-arm.gltf" "$in/char-image-uri.gltf"
character_refused "an image URI out of the folder" "leaves the file's folder" "$in/char-image-uri.gltf"
character_refused "a missing external buffer" "missing\.bin" "$in/char-missing-bin.gltf"
character_refused "--arm-bones naming no node" "no node is named NoSuchBone" "$in/char-arm.gltf" \
  --arm-bones NoSuchBone,ForeArm.R
refuses "a .vrm clip of a plain .glb character" "needs a VRM character" "$work/out/clip.vrm" -- \
  fit "$wav" --character "$in/char-arm.glb" -o "$work/out/clip.vrm"
refuses "a missing character file" "No such file" "$in/char-none.glb" -- \
  fit "$wav" --character "$in/char-none.glb" -o "$work/out/clip.glb"

summary
