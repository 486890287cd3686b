#!/usr/bin/env bash
# Hostile characters (issue 25) through the CLI (fit --character): JSON nested
# deep anywhere or holding millions of values, a character or the files it
# names that are FIFOs, devices, folders, missing, empty or unreadable, URIs
# that decode out of the folder, 100000 animations, quaternions whose norm
# overflows, numbers out of range, required extensions, long joint names and
# names that would drive the terminal. Each refusal exits 1 with exactly one
# line on standard error, "intomo: " + the file + the reason, and leaves no
# output; each accepted file gives a correct clip. Every case runs as the
# user running the test and, when that is root, again as nobody (setpriv).
# The files come from make_bad_inputs (hostile-*); time and memory are
# measured by bench/hostile/run.sh, not here (the timeouts only catch hangs).
# usage: hostile_character_test.sh INTOMO MAKE_BAD_INPUTS SOURCE_DIR BUILD_DIR
set -u
# The system's programs (as ctest runs the tests), which nobody can run too.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
src=$(cd "$3" && pwd)
. "$(dirname "$0")/refusal.sh"
refusal_setup hostile_character "$1" "$4" "$2"
cp "$src/samples/one-accent.wav" "$work/voice.wav"
wav=$work/voice.wav
hand_check=$src/tests/node/hand_check.mjs

# What the external-file cases name, beside the characters.
mkfifo "$in/fifo.png"
if ! mknod "$in/device.png" c 1 3 2>/dev/null; then
  ln -s /dev/zero "$in/device.png" # not root: a link out of the folder to a device
fi
mkdir "$in/folder.png"
: > "$in/empty.png"
printf '\x89PNG\r\n\x1a\n' > "$in/good.png"
printf 'abcd' > "$in/unreadable.png"
chmod 000 "$in/unreadable.png"
printf 'SECRET' > "$work/outside.png"
mkfifo "$in/fifo.gltf"
mkdir "$in/folder.gltf"

# refuses DESCRIPTION PATTERN NAMED -- ARGS... (tests/refusal.sh): intomo as
# $user, exit 1, exactly one stderr line starting "intomo: " that contains
# NAMED, matches PATTERN and holds no control byte, and nothing in $out.
# character_refused DESCRIPTION PATTERN FILE [OPTIONS...]
character_refused() {
  local what=$1 pattern=$2 file=$3
  shift 3
  refuses "$what" "$pattern" "$file" -- fit "$wav" --character "$file" \
    -o "$out/clip.glb" --csv "$out/clip.csv" "$@"
}
# accepted DESCRIPTION FILE [OPTIONS...]: exit 0 and a clip, as $user.
accepted() {
  local what="$user: $1" file=$2
  shift 2
  rm -rf "${out:?}"/*
  if run "$user" fit "$wav" --character "$file" -o "$out/clip.glb" --csv "$out/clip.csv" \
    --report "$out/fit.json" -q "$@" 2> "$work/stderr" && [ -s "$out/clip.glb" ]; then ok
  else bad "$what: no clip: $(head -c 300 "$work/stderr")"; return 1; fi
}
# The JSON of a GLB's first chunk, for checks with node.
glb_json() {
  node -e 'const b = require("fs").readFileSync(process.argv[1]);
    process.stdout.write(b.subarray(20, 20 + b.readUInt32LE(12)).toString());' "$1"
}

for user in "${users[@]}"; do
  out=$work/out-$user
  mkdir -p "$out"
  [ "$user" = nobody ] && chown nobody:nogroup "$out"

  # The good arm loads (else the refusals below prove nothing).
  accepted "the arm the hostile files are made from" "$in/char-arm.gltf"

  # JSON nested deep: the 40 KB file that crashed (SIGSEGV), a million
  # levels, objects, other places (the top level, an unknown member, a
  # material's extensions), a GLB's JSON chunk.
  for f in deep-node-extras.gltf deep-million.gltf deep-top-objects.gltf deep-unknown-257.gltf \
    deep-extensions.gltf deep.glb; do
    character_refused "JSON nested deep ($f)" "nests deeper than 256 levels" "$in/hostile-$f"
  done
  accepted "JSON nested 255 levels" "$in/hostile-deep-255.gltf"
  accepted "brackets and escaped quotes in a string" "$in/hostile-brackets-in-string.gltf"
  # Millions of values: 3 million small arrays (30 MB), 3 million numbers.
  character_refused "three million small arrays" "more than 2000000 values" \
    "$in/hostile-wide.gltf"
  character_refused "three million numbers" "more than 2000000 values" \
    "$in/hostile-wide-numbers.gltf"

  # The character itself: a FIFO (blocked forever before), a folder
  # ("cannot be read" before), devices.
  character_refused "a FIFO as the character" "is a FIFO" "$in/fifo.gltf"
  character_refused "a folder as the character" "is a folder, not a character file" \
    "$in/folder.gltf"
  character_refused "/dev/zero as the character" "is a character device" /dev/zero
  character_refused "/dev/null as the character" "is a character device" /dev/null
  # Files the character names, images and buffers alike: one rule.
  for kind in image buffer; do
    character_refused "a $kind URI naming a FIFO" "$kind 0 \(fifo.png\) is a FIFO" \
      "$in/hostile-$kind-fifo.gltf"
    if [ -L "$in/device.png" ]; then
      character_refused "a $kind URI naming a link to a device" "leads out of the file's folder" \
        "$in/hostile-$kind-device.gltf"
    else
      character_refused "a $kind URI naming a device" "$kind 0 \(device.png\) is a character device" \
        "$in/hostile-$kind-device.gltf"
    fi
    character_refused "a $kind URI naming a folder" "$kind 0 \(folder.png\) is a folder" \
      "$in/hostile-$kind-folder.gltf"
    character_refused "a missing $kind" "$kind 0 \(missing.png\) does not exist" \
      "$in/hostile-$kind-missing.gltf"
    character_refused "an empty $kind file" "$kind 0 \(empty.png\) is empty" \
      "$in/hostile-$kind-empty.gltf"
    if [ "$user" != root ]; then
      character_refused "an unreadable $kind file" "$kind 0 \(unreadable.png\) cannot be read" \
        "$in/hostile-$kind-unreadable.gltf"
    fi
    character_refused "a $kind URI %2e%2e/ (../ decoded)" "leaves the file's folder" \
      "$in/hostile-$kind-percent-parent.gltf"
    character_refused "a $kind URI with %00" "NUL byte" "$in/hostile-$kind-percent-nul.gltf"
  done
  # A readable image is embedded: the clip names no external file.
  if accepted "an image beside the character" "$in/hostile-image-good.gltf"; then
    if glb_json "$out/clip.glb" | node -e 'const j = JSON.parse(require("fs").readFileSync(0));
        process.exit(j.images.length === 1 && j.images[0].bufferView !== undefined &&
                     j.images[0].uri === undefined ? 0 : 1);'; then ok
    else bad "$user: the image beside the character is not embedded in the clip"; fi
  fi
  character_refused "a data: URI shorter than its byteLength" "holds 3 bytes, not its byteLength 8" \
    "$in/hostile-data-uri-short.gltf"
  character_refused "a data: URI of a type glTF does not name" "not base64 of a type glTF names" \
    "$in/hostile-data-uri-type.gltf"

  # 50000 animations Reach, Reach.1, ...: the clip's is Reach.50000 (they
  # took 70 s when each candidate was searched for among all of them, 300 s
  # on this project's machine; the 60 s timeout of run() fails that).
  if accepted "50000 animations" "$in/hostile-animations.gltf"; then
    if grep -q '"animation": *"Reach.50000"' "$out/fit.json"; then ok
    else bad "$user: 50000 animations: the clip's animation is not Reach.50000: $(grep -o '"animation": *"[^"]*"' "$out/fit.json")"; fi
  fi

  # Quaternions whose squared norm overflows or underflows: the same clip as
  # the unit quaternion (the CSV), and three.js puts the hand on it.
  if accepted "a unit quaternion" "$in/hostile-quaternion-unit.gltf"; then
    cp "$out/clip.csv" "$work/unit.csv"
    for size in huge tiny; do
      if accepted "a $size quaternion" "$in/hostile-quaternion-$size.gltf"; then
        cmp -s "$out/clip.csv" "$work/unit.csv" && ok ||
          bad "$user: the $size quaternion's motion differs from the unit one's"
        if node "$hand_check" "$out/clip.glb" "$out/clip.csv" Hand.R > "$work/hand" 2>&1; then ok
        else bad "$user: the $size quaternion's clip in three.js: $(cat "$work/hand")"; fi
      fi
    done
  fi
  character_refused "a zero quaternion" "node 1 \(Spine\): its rotation \[0, 0, 0, 0\] is not a rotation" \
    "$in/hostile-quaternion-zero.gltf"
  character_refused "a quaternion of 3 numbers" "node 1 \(Spine\) has a rotation that is not 4 numbers" \
    "$in/hostile-quaternion-short.gltf"
  # Numbers out of range, blamed on the file and the field (a scale of 1e300
  # was blamed on the WAV).
  character_refused "a scale of 1e300" "node 1 \(Spine\): its scale \[1e\+300" \
    "$in/hostile-scale-1e300.gltf"
  if grep -qF "$wav" "$work/stderr"; then bad "$user: the scale of 1e300 is blamed on the voice"; else ok; fi
  character_refused "a scale of 1e5 (an arm 55 km long)" "its arm \(3e\+04 \+ 2.5e\+04 units long, at world scale 1e\+05\) gives a reach the fit cannot take" \
    "$in/hostile-scale-1e5.gltf"
  character_refused "a matrix moving 1e300" "its matrix has 1e\+300 at index 12" \
    "$in/hostile-translation-1e300.gltf"
  character_refused "scales multiplying out of range" "node 1 \(n1\): its rest world transform is out of range" \
    "$in/hostile-scale-chain.gltf"

  # Required extensions: the clip keeps Draco and Basis, the page cannot show
  # them; an unknown one and meshopt (its buffer offsets) are refused.
  accepted "a character that requires Draco, no page" "$in/hostile-requires-draco.gltf"
  character_refused "--html with a character that requires Draco" "requires KHR_draco_mesh_compression" \
    "$in/hostile-requires-draco.gltf" --html "$out/page.html"
  character_refused "--html with a character that requires Basis" "requires KHR_texture_basisu" \
    "$in/hostile-requires-basisu.gltf" --html "$out/page.html"
  character_refused "a character that requires an unknown extension" "requires the extension EXT_intomo_unknown" \
    "$in/hostile-requires-unknown.gltf"
  character_refused "a character that uses meshopt" "uses EXT_meshopt_compression" \
    "$in/hostile-uses-meshopt.gltf"
  accepted "a character that requires KHR_texture_transform, with the page" \
    "$in/hostile-requires-transform.gltf" --html "$out/page.html"

  # Joint names that agree in their first 200 bytes: --arm-bones takes them
  # whole (they were cut to 127 bytes and collided).
  j200=$(printf 'J%.0s' $(seq 1 200))
  if accepted "--arm-bones names of 204 and 205 bytes" "$in/hostile-long-names.gltf" \
    --arm-bones "${j200}Upper,${j200}Fore,Hand"; then
    if tr -d ' \n' < "$out/fit.json" | grep -q '"arm_nodes":{"upper":2,"forearm":3,"hand":4}'; then ok
    else bad "$user: --arm-bones with long names: not nodes 2, 3, 4: $(tr -d ' \n' < "$out/fit.json" | grep -o '"arm_nodes":[^]]*]')"; fi
  fi
  character_refused "--arm-bones naming a long name no node has" "no node is named ${j200}None" \
    "$in/hostile-long-names.gltf" --arm-bones "${j200}None,${j200}Fore"

  # A name that would drive the terminal: escaped in the message.
  evil="$in/evil$(printf '\033[2J\342\200\256')txt.gltf" # ESC [ 2 J, U+202E (right-to-left override)
  cp "$in/char-not-gltf.glb" "$evil"
  refuses "a character named with ESC and RLO" 'evil\\x1B\[2J\\u\{202E\}txt\.gltf: not glTF' \
    "$in/evil" -- fit "$wav" --character "$evil" -o "$out/clip.glb"
  rm -f "$evil"

  # Too large, refused before being read.
  truncate -s 193M "$in/big.glb" && truncate -s 65M "$in/big.gltf"
  character_refused "a 193 MiB character" "larger than 201326592 bytes" "$in/big.glb"
  character_refused "a 65 MiB .gltf" "its JSON is larger than 64 MiB" "$in/big.gltf"
  rm -f "$in/big.glb" "$in/big.gltf"
done

summary
