#!/usr/bin/env bash
# The preview page (`intomo fit --html`) in a real browser: headless Chromium
# through the pinned playwright-core opens each page from file:// and
# tests/node/preview_test.mjs checks it against the CSV of the same run (no
# console error, no request leaving the file, a 3-D view that is not blank,
# the hand and the audio where the CSV says after seek(t), the plot's
# playhead and click-to-seek, the voice in the page the input from the
# report's active_start_s; the layout at 800x600 and 1600x900, the hand, the
# path, the start and the target in view at every key, the keys, the title,
# a session's links). The pages: a sample on the built-in figure,
# the same voice on two test characters (a glTF and a VRM 0.x), and a 3 s
# take at 44.1 kHz, whose page must stay under 2 MB.
#
# usage: bash tests/preview_test.sh PATH_TO_intomo_cli PATH_TO_synth-voice SOURCE_DIR BUILD_DIR
#
# Screenshots go to BUILD_DIR/preview/ (NAME-mid.png the 3-D view, NAME-page.png
# the whole page, NAME-WxH.png the window at 800x600, 1280x800 and 1600x900). The work directory is removed when everything passes and
# kept, for a look, when something fails.
# Exit status: 0 pass, 1 some check fails, 2 setup problem.
set -u
. "$(dirname "$0")/lib.sh"
test_begin preview 4 4 "PATH_TO_intomo_cli PATH_TO_synth-voice SOURCE_DIR BUILD_DIR" "$@"
cli=$1 synth=$2 src=$3 build=$4
MAX_PAGE_BYTES=2000000
need_executable "$cli"
need_node "$src" playwright-core
make_work "$build"

# fit NAME INPUT [FIT OPTIONS...]: writes NAME.glb|vrm, NAME.csv and NAME.html.
pairs=()
fit() {
  local name=$1 input=$2 clip=$work/$1.glb
  shift 2
  case " $* " in *" --character "*.vrm" "*) clip=$work/$name.vrm ;; esac
  if "$cli" fit "$input" -o "$clip" --csv "$work/$name.csv" --html "$work/$name.html" -q "$@" \
       > "$work/$name.log" 2>&1 && [ -s "$work/$name.html" ]; then
    ok "$name: intomo fit --html wrote the page ($(wc -c < "$work/$name.html") bytes)"
    pairs+=("$work/$name.html:$work/$name.csv:$input")
  else
    bad "$name: intomo fit --html failed: $(cat "$work/$name.log")"
  fi
}

chars=$src/tests/data/characters
fit three-accents "$src/samples/three-accents.wav"
fit rigged-figure "$src/samples/three-accents.wav" --character "$chars/RiggedFigure.glb"
fit robot "$src/samples/three-accents.wav" --character "$chars/debug_robot.vrm"

# A 3 s take at 44.1 kHz (two accents), for the page's size.
if "$synth" -o "$work/take3s.wav" --rate 44100 --duration 3 --pad 0.1 \
     --accent 0.8:5:0.5 --accent 2.1:4:0.6 > "$work/synth.log" 2>&1; then
  fit take3s "$work/take3s.wav"
  if [ -s "$work/take3s.html" ]; then
    size=$(wc -c < "$work/take3s.html")
    if [ "$size" -lt "$MAX_PAGE_BYTES" ]; then
      ok "take3s: the page of a 3 s take is $size bytes (< $MAX_PAGE_BYTES)"
    else
      bad "take3s: the page of a 3 s take is $size bytes (>= $MAX_PAGE_BYTES)"
    fi
  fi
else
  bad "synth-voice failed: $(cat "$work/synth.log")"
fi

# A take's page of a record session links to the takes before and after it
# (record writes those links; here they are put in by hand).
links=()
if [ -s "$work/three-accents.html" ] && [ -s "$work/take3s.html" ]; then
  sed 's|id="intomo-links">{"take":0,"previous":null,"next":null}|id="intomo-links">{"take":2,"previous":{"page":"three-accents.html","take":1},"next":{"page":"take3s.html","take":3}}|' \
    "$work/three-accents.html" > "$work/take-2.html"
  if grep -q '"next":{"page":"take3s.html"' "$work/take-2.html"; then
    links=(--links "$work/take-2.html")
  else
    bad "take-2.html: the links section of three-accents.html is not where the test expects it"
  fi
fi

status=0
if [ "${#pairs[@]}" -gt 0 ]; then
  node "$src/tests/node/preview_test.mjs" --build-dir "$build" "${links[@]}" "${pairs[@]}"
  status=$?
fi
echo "preview pages: $passed passed, $failed failed"
[ "$failed" -eq 0 ] || exit 1
exit "$status"
