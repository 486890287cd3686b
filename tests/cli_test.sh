#!/usr/bin/env bash
# End-to-end tests of the command-line tool: every sample through `fit`,
# standard input, and bad input (exit status, one-line message naming the
# input and the reason, no output left behind).
# usage: cli_test.sh INTOMO SOURCE_DIR BUILD_DIR
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin cli "" "$@"
make_work "$build"

# CSV rows: first at the start, last at the target, within 1e-6 m.
check_ends() { # csv sx sy sz tx ty tz
  awk -F, -v sx="$2" -v sy="$3" -v sz="$4" -v tx="$5" -v ty="$6" -v tz="$7" '
    function abs(v) { return v < 0 ? -v : v }
    NR == 1 { if ($0 != "time_s,audio_time_s,x,y,z,vx,vy,vz,speed,target_speed") exit 2; next }
    NR == 2 { if (abs($3-sx) > 1e-6 || abs($4-sy) > 1e-6 || abs($5-sz) > 1e-6 || $1 != 0) exit 3 }
    { last = $0; n = NR }
    END { if (n < 3) exit 4; split(last, f, ",");
          if (abs(f[3]-tx) > 1e-6 || abs(f[4]-ty) > 1e-6 || abs(f[5]-tz) > 1e-6) exit 5 }' "$1"
}

samples_of "$src"
for wav in "${samples[@]}"; do
  name=$(basename "$wav" .wav)
  if "$cli" fit "$wav" -o "$work/$name.glb" --csv "$work/$name.csv" -q 2>"$work/err"; then ok
  else bad "fit $wav: $(cat "$work/err")"; continue; fi
  [ -s "$work/$name.glb" ] && ok || bad "$name.glb not written"
  if check_ends "$work/$name.csv" -0.2 0.76 0.25 -0.2 0.82 0.55; then ok
  else bad "$name.csv: first row is not the start or last row not the target (awk rc $?)"; fi
done

# Explicit start, target, fps and .gltf output.
wav=${samples[0]}
if "$cli" fit "$wav" -o "$work/x.gltf" --csv "$work/x.csv" --start 0,1,0 --target 0.3,1.1,0.4 \
     --fps 30 --rig none -q; then ok; else bad "fit with --start/--target/--fps"; fi
grep -q '"RightArm"' "$work/x.gltf" && bad "--rig none still wrote a body" || ok
# The body: the built-in figure at its table with the cup, by default.
"$cli" fit "$wav" -o "$work/arm.gltf" -q && grep -q '"name": "RightArm"' "$work/arm.gltf" &&
  grep -q '"name": "RightHand"' "$work/arm.gltf" && grep -q '"name": "Table"' "$work/arm.gltf" &&
  grep -q '"name": "intomo Cup"' "$work/arm.gltf" && ok || bad "the default clip has no figure"
"$cli" fit "$wav" -o "$work/arm2.glb" --shoulder 0,1,0.3 --upper-arm 0.35 --forearm 0.3 \
  --start 0,0.8,0.5 --target 0.1,0.9,0.7 -q && ok || bad "--shoulder/--upper-arm/--forearm"
[ -s "$work/x.gltf" ] && [ -s "$work/x.bin" ] && ok || bad "x.gltf + x.bin not written"
check_ends "$work/x.csv" 0 1 0 0.3 1.1 0.4 && ok || bad "x.csv ends"
rows=$(($(wc -l < "$work/x.csv") - 1))
dur=$(tail -n 1 "$work/x.csv" | cut -d, -f1)
expect=$(awk -v d="$dur" 'BEGIN { n = int(d * 30 + 1e-9) + 1; if (d - (n - 1) / 30 >= 1e-4) n++; print n }')
[ "$rows" = "$expect" ] && ok || bad "--fps 30: $rows rows for $dur s, expected $expect"

# --name=value is --name value.
"$cli" fit "$wav" --output="$work/eq.gltf" --csv="$work/eq.csv" --start=0,1,0 --target=0.3,1.1,0.4 \
  --fps=30 --rig=none -q && cmp -s "$work/eq.csv" "$work/x.csv" && ok || bad "--name=value differs from --name value"
# Free end: the hand still ends at the target.
"$cli" fit "$wav" -o "$work/f.glb" --csv "$work/f.csv" --free-end -q && ok || bad "--free-end"
check_ends "$work/f.csv" -0.2 0.76 0.25 -0.2 0.82 0.55 && ok || bad "--free-end ends"

# Standard input gives the same motion as the file.
if "$cli" fit - -o "$work/stdin.glb" --csv "$work/stdin.csv" -q < "$wav"; then ok
else bad "fit - < $wav"; fi
"$cli" fit "$wav" -o "$work/file.glb" --csv "$work/file.csv" -q
cmp -s "$work/stdin.csv" "$work/file.csv" && ok || bad "stdin and file CSVs differ"
cmp -s "$work/stdin.glb" "$work/file.glb" || true # the input name differs in extras

# Deterministic: the same input gives byte-identical outputs.
"$cli" fit "$wav" -o "$work/again.glb" --csv "$work/again.csv" -q
"$cli" fit "$wav" -o "$work/again2.glb" --csv "$work/again2.csv" -q
cmp -s "$work/again.csv" "$work/again2.csv" && ok || bad "CSV not deterministic"

# contour: the CSV header and one row per frame.
"$cli" contour "$wav" -o "$work/c.csv" && ok || bad "contour -o"
[ "$(head -n 1 "$work/c.csv")" = "time_s,f0_hz,voiced_prob,loudness_db,feature" ] && ok ||
  bad "contour header: $(head -n 1 "$work/c.csv")"
"$cli" contour "$wav" | cmp -s - "$work/c.csv" && ok || bad "contour to stdout differs"
"$cli" contour "$wav" -o "$work/c2.csv" --plot "$work/c2.svg" && ok || bad "contour --plot"
cmp -s "$work/c.csv" "$work/c2.csv" && grep -q '<path class="f0"' "$work/c2.svg" && ok || bad "contour --plot output"

# -v adds the stage timings; -q prints nothing.
"$cli" fit "$wav" -o "$work/t.glb" -v > "$work/t.out" 2> /dev/null && grep -Eq "^stages: decode [0-9.]+ ms, analyse [0-9.]+ ms, segment [0-9.]+ ms, fit [0-9.]+ ms .*export [0-9.]+ ms$" "$work/t.out" && ok || bad "-v: $(cat "$work/t.out")"
[ -z "$("$cli" fit "$wav" -o "$work/t.glb" -q -v)" ] && ok || bad "-q is not quiet"
# Ceres's log stays off the terminal unless -v asks for it.
"$cli" fit "$src/samples/three-accents.wav" -o "$work/t.glb" 2> "$work/t.err" > /dev/null
[ ! -s "$work/t.err" ] && ok || bad "a plain fit wrote to stderr: $(cat "$work/t.err")"
"$cli" fit "$src/samples/three-accents.wav" -o "$work/t.glb" -v 2> "$work/t.err" > /dev/null
grep -q "Ceres Solver Report" "$work/t.err" && ok || bad "-v did not show the Ceres report"

# Help and version.
"$cli" --help | grep -q "intomo fit INPUT" && ok || bad "--help"
# `intomo` alone: a short usage (at most 15 lines, none wider than 80
# columns) on standard error, where the rest is, exit 1.
"$cli" > "$work/alone.out" 2> "$work/alone.err"
rc=$?
[ $rc -eq 1 ] && [ ! -s "$work/alone.out" ] && [ "$(wc -l < "$work/alone.err")" -le 15 ] &&
  [ "$(awk '{ if (length($0) > w) w = length($0) } END { print w }' "$work/alone.err")" -lt 80 ] &&
  grep -q "intomo --help" "$work/alone.err" && grep -q "^usage: intomo fit INPUT" "$work/alone.err" &&
  grep -q "intomo record" "$work/alone.err" && ok ||
  bad "intomo alone: exit $rc, $(wc -l < "$work/alone.err") lines: $(cat "$work/alone.err")"
# The help names .vrm with the clips, and MP3 with the formats; so does the
# short usage.
"$cli" --help > "$work/help.txt"
grep -q "^usage: intomo fit INPUT -o CLIP.glb|CLIP.gltf|CLIP.vrm" "$work/help.txt" &&
  grep -q "^       intomo record -o CLIP.glb|CLIP.gltf|CLIP.vrm" "$work/help.txt" &&
  grep -q "(WAV, FLAC, Ogg, MP3, AIFF" "$work/help.txt" && grep -q "MP3" "$work/alone.err" &&
  grep -q "\.vrm" "$work/alone.err" && ok || bad "--help or the short usage leaves out .vrm or MP3"
# One scale for levels: record's help and messages say dBFS; the defaults
# in the help are record's own (60 s, 1 s, 44100 Hz).
grep -q -- "--seconds S            the longest take, seconds (default 60)" "$work/help.txt" &&
  grep -q "heard (default 1; 0: never)" "$work/help.txt" && grep -q "(default 44100, or the" "$work/help.txt" &&
  ok || bad "record's defaults in --help"
"$cli" fit --help | grep -q -- "--target X,Y,Z" && ok || bad "fit --help"
"$cli" --version | grep -Eq "^intomo [0-9]+\.[0-9]+\.[0-9]+$" && ok || bad "--version"

# A long voice spreads the reach thin: a 46 s hum (three-accents, 20 times)
# gets a note with what helps, and its 59 via-points are not all listed.
if command -v sox > /dev/null; then
  sox $(for i in $(seq 1 20); do echo "$src/samples/three-accents.wav"; done) "$work/long.wav"
  "$cli" fit "$work/long.wav" -o "$work/long.glb" > "$work/long.out" 2>&1
  grep -Eq "^note: the 4[0-9.]+ s voice spreads the 0.31 m reach thin \(the hand's peak speed is 0.0[0-9]+ m/s\); for a brisker reach trim the audio to the gesture, follow one stretch of it \(--longest-stretch\), or give a shorter --duration \([0-9.]+ s would make the peak about 0.5 m/s\)$" "$work/long.out" &&
    grep -Eq "^59 via-points, at( [0-9.]+,){7} \.\.\. [0-9.]+ s of motion time \(--report lists them all\)$" "$work/long.out" &&
    ok || bad "a 46 s hum: no thin-reach note or a full via-point list: $(cat "$work/long.out")"
  # Not for a voice of an ordinary length; but for one whose arm is five
  # times the figure's (the threshold is in the body's scale).
  "$cli" fit "$src/samples/three-accents.wav" -o "$work/short.glb" > "$work/short.out" 2>&1
  "$cli" fit "$src/samples/three-accents.wav" -o "$work/big.glb" --upper-arm 1.5 --forearm 1.5 > "$work/big.out" 2>&1
  ! grep -q "reach thin" "$work/short.out" && grep -q "reach thin" "$work/big.out" && ok ||
    bad "the thin-reach note: for a 2 s voice $(grep -c 'reach thin' "$work/short.out"), for a 5x arm $(grep -c 'reach thin' "$work/big.out")"
fi

# Multi-peak samples: one segment, and one speed bump, per accent (the
# samples are named for their accent count).
count_bumps() { # csv: local maxima of the speed column rising 10% of the peak above the valleys
  awk -F, 'NR > 1 { v[++n] = $9; if ($9 > top) top = $9 }
    END { bumps = 0; low = v[1]; rising = 0
      for (i = 2; i <= n; i++) {
        if (v[i] < low) low = v[i]
        if (!rising && v[i] - low > 0.1 * top) { rising = 1; high = v[i] }
        if (rising) { if (v[i] > high) high = v[i]
          if (high - v[i] > 0.1 * top) { bumps++; rising = 0; low = v[i] } } }
      if (rising) bumps++
      print bumps }' "$1"
}
for pair in one-accent:1 two-accents:2 three-accents:3 five-accents:5 hum:1 low-voice:2 high-voice:2; do
  name=${pair%%:*} accents=${pair##*:}
  "$cli" fit "$src/samples/$name.wav" -o "$work/m.glb" --csv "$work/m.csv" --report "$work/m.json" \
    --plot "$work/m.svg" -q
  # The plot: both curves, one marker per peak and one per via-point.
  [ "$(grep -c '<path class="target-speed"' "$work/m.svg")" = 1 ] &&
    [ "$(grep -c '<path class="hand-speed"' "$work/m.svg")" = 1 ] &&
    [ "$(grep -c 'class="peak"' "$work/m.svg")" = "$accents" ] &&
    [ "$(grep -c 'class="via"' "$work/m.svg")" = "$((accents - 1))" ] && ok ||
    bad "$name.svg: curves or markers missing"
  segs=$(grep -m1 '"segment_count"' "$work/m.json" | grep -o '[0-9]*' | tail -1)
  fit_segs=$(awk '/"fit"/ { f = 1 } f && /"segment_count"/ { gsub(/[^0-9]/, ""); print; exit }' "$work/m.json")
  [ "$fit_segs" = "$accents" ] && ok || bad "$name: $fit_segs segments, expected $accents"
  bumps=$(count_bumps "$work/m.csv")
  [ "$bumps" = "$accents" ] && ok || bad "$name: $bumps speed bumps, expected $accents"
done
# --segments 1 --knots none is the paper's single segment: one bump; with
# shape knots (the default) one segment still follows all three accents.
"$cli" fit "$src/samples/three-accents.wav" -o "$work/s1.glb" --csv "$work/s1.csv" --segments 1 --knots none -q && ok || bad "--segments 1 --knots none"
[ "$(count_bumps "$work/s1.csv")" = 1 ] && ok || bad "--segments 1 --knots none gave $(count_bumps "$work/s1.csv") bumps"
"$cli" fit "$src/samples/three-accents.wav" -o "$work/s1.glb" --csv "$work/s1.csv" --segments 1 -q && ok || bad "--segments 1"
[ "$(count_bumps "$work/s1.csv")" = 3 ] && ok || bad "--segments 1 with shape knots gave $(count_bumps "$work/s1.csv") bumps"
# A voice that starts on an accent and falls from it: the start is a peak
# (two segments), and with --no-edge-peaks scipy's rule (one).
if [ -x "$build/synth-voice" ]; then
  "$build/synth-voice" fujisaki -o "$work/edge.wav" --base-hz 140 --accent 0.0:0.35:0.6 \
    --accent 0.8:1.05:0.5 --voice 0.2:1.5 -q 2>/dev/null
  "$cli" segment "$work/edge.wav" > "$work/edge.txt" && grep -q "2 peaks" "$work/edge.txt" &&
    grep -q "^peak    0\.2" "$work/edge.txt" && ok || bad "edge peak: $(cat "$work/edge.txt")"
  "$cli" segment "$work/edge.wav" --no-edge-peaks > "$work/edge.txt" && grep -q "1 peak " "$work/edge.txt" &&
    ok || bad "--no-edge-peaks: $(cat "$work/edge.txt")"
else
  bad "no synth-voice in $build"
fi
# --segments 2 on three accents keeps two.
"$cli" fit "$src/samples/three-accents.wav" -o "$work/s2.glb" --report "$work/s2.json" --segments 2 -q && ok || bad "--segments 2"
grep -q '"segments": "count"' "$work/s2.json" && ok || bad "--segments 2 mode not in the report"
# Via-points by hand.
"$cli" fit "$wav" -o "$work/v.glb" --csv "$work/v.csv" --via 0.3,0.6 --lead 0 > "$work/v.out" && ok || bad "--via 0.3,0.6"
grep -q "via-points at 0.300, 0.600 s" "$work/v.out" && ok || bad "--via summary: $(cat "$work/v.out")"
# Via-points count from the voiced onset: a lead-in comes before them, and
# the summary gives them in motion time.
"$cli" fit "$wav" -o "$work/v.glb" --via 0.3,0.6 --lead 0.2,0 > "$work/v.out" &&
  grep -q "via-points at 0.500, 0.800 s" "$work/v.out" &&
  grep -q "^the hand moves 0.20 s before the voice begins and 0.00 s after it ends$" "$work/v.out" &&
  ok || bad "--via with --lead: $(cat "$work/v.out")"
# --knots and --lead refuse what they cannot use.
for bad_value in "--knots 0" "--knots many" "--knots 1.5" "--lead -1" "--lead 1,2,3" "--lead x" "--knot-spacing 0"; do
  "$cli" fit "$wav" -o "$work/bad.glb" $bad_value 2> "$work/bad.err" && bad "$bad_value accepted" ||
    { [ "$(wc -l < "$work/bad.err")" = 1 ] && grep -q "^intomo: ${bad_value%% *} " "$work/bad.err" && [ ! -e "$work/bad.glb" ] && ok ||
      bad "$bad_value: $(cat "$work/bad.err")"; }
done
# k: fixed and free.
"$cli" fit "$wav" -o "$work/k.glb" --report "$work/k.json" --k 0.05 -q && ok || bad "--k 0.05"
grep -q '"k_m_per_s": 0.05,' "$work/k.json" && ok || bad "--k 0.05 not used: $(grep k_m_per_s "$work/k.json")"
"$cli" fit "$wav" -o "$work/kf.glb" --k free -q && ok || bad "--k free"
# segment: a table, or JSON with one valley between each pair of peaks.
"$cli" segment "$src/samples/three-accents.wav" > "$work/seg.txt" && ok || bad "segment"
[ "$(grep -c '^peak' "$work/seg.txt")" = 3 ] && [ "$(grep -c '^valley' "$work/seg.txt")" = 2 ] && ok ||
  bad "segment table: $(cat "$work/seg.txt")"
"$cli" segment "$src/samples/three-accents.wav" --json > "$work/seg.json" && ok || bad "segment --json"
node -e 'const j = JSON.parse(require("fs").readFileSync(process.argv[1]));
  if (j.peaks.length !== 3 || j.valleys.length !== 2) process.exit(1);
  for (let i = 0; i < 2; i++) if (!(j.peaks[i].time_s < j.valleys[i].time_s && j.valleys[i].time_s < j.peaks[i + 1].time_s)) process.exit(1);' \
  "$work/seg.json" && ok || bad "segment --json: $(cat "$work/seg.json")"
# Report and plot; deterministic outputs (the report's solve time aside).
"$cli" fit "$src/samples/two-accents.wav" -o "$work/d1.glb" --csv "$work/d1.csv" --report "$work/d1.json" --plot "$work/d1.svg" -q
"$cli" fit "$src/samples/two-accents.wav" -o "$work/d2.glb" --csv "$work/d2.csv" --report "$work/d2.json" --plot "$work/d2.svg" -q
for ext in glb csv svg; do cmp -s "$work/d1.$ext" "$work/d2.$ext" && ok || bad "$ext not byte-identical"; done
diff <(grep -v solve_time_s "$work/d1.json") <(grep -v solve_time_s "$work/d2.json") > /dev/null && ok || bad "report differs"
node -e 'const j = JSON.parse(require("fs").readFileSync(process.argv[1]));
  if (!(j.fit.r_squared > 0 && j.fit.segment_count === 2 && j.via_points.length === 1 && j.input.sample_rate_hz === 22050)) process.exit(1)' \
  "$work/d1.json" && ok || bad "report content"
[ "$(grep -c 'class="via"' "$work/d1.svg")" = 1 ] && [ "$(grep -c 'class="peak"' "$work/d1.svg")" = 2 ] && ok ||
  bad "plot markers: $(grep -c 'class="via"' "$work/d1.svg") via, $(grep -c 'class="peak"' "$work/d1.svg") peaks"

# A poor fit says why: a glide up ends at its peak pitch, which a hand coming
# to rest cannot follow (--free-end can); a glide down starts at its peak,
# and the hand starts at rest (a start velocity along the reach can follow).
if command -v sox > /dev/null; then
  sox -n "$work/rise.wav" synth 1.0 sine 150-300 vol 0.5 && sox -n "$work/fall.wav" synth 1.0 sine 300-150 vol 0.5
  # One quintic (--knots none, no lead): a voice high at an end where the
  # hand must rest cannot be followed, and the summary says why. With the
  # defaults (shape knots, a lead-in or lead-out) the same glides fit.
  for glide in rise fall; do
    "$cli" fit "$work/$glide.wav" -o "$work/h.glb" --report "$work/h.json" > "$work/h.out" &&
      ! grep -q "^note:" "$work/h.out" &&
      awk '/"r_squared"/ { gsub(/[^0-9.]/, ""); exit !($0 >= 0.95) }' "$work/h.json" &&
      ok || bad "$glide glide with the defaults: $(cat "$work/h.out")"
  done
  "$cli" fit "$work/rise.wav" -o "$work/h.glb" --knots none > "$work/h.out" &&
    grep -q "^note: the voice ends at 100% of its peak pitch but the hand comes to rest; .*--free-end$" "$work/h.out" &&
    ! grep -q "starts at" "$work/h.out" && ok || bad "rising glide, no end note: $(cat "$work/h.out")"
  "$cli" fit "$work/rise.wav" -o "$work/h.glb" --knots none --free-end > "$work/h.out" && ! grep -q "^note:" "$work/h.out" &&
    ok || bad "rising glide with --free-end still noted: $(cat "$work/h.out")"
  "$cli" fit "$work/fall.wav" -o "$work/h.glb" --knots none > "$work/h.out" &&
    grep -q "^note: the voice starts at 100% of its peak pitch but the hand starts at rest; .*--start-velocity$" "$work/h.out" &&
    ! grep -q "ends at" "$work/h.out" && ok || bad "falling glide, no start note: $(cat "$work/h.out")"
  "$cli" fit "$work/fall.wav" -o "$work/h.glb" --knots none --free-end --start-velocity 0,0.114,0.569 > "$work/h.out" &&
    ! grep -q "^note:" "$work/h.out" && ok || bad "falling glide with a start velocity still noted: $(cat "$work/h.out")"
  # A stereo take with one channel phase-inverted: the average cancels, the
  # louder channel is used alone, and the summary says so.
  sox "$src/samples/three-accents.wav" -c 2 "$work/inverted.wav" remix 1 1v-0.9 &&
    "$cli" fit "$work/inverted.wav" -o "$work/h.glb" > "$work/h.out" &&
    grep -q "^note: the 2 channels cancel when averaged (one is phase-inverted): channel 1 alone was used$" "$work/h.out" &&
    grep -q "^[^ ]*inverted.wav: 3 segments" "$work/h.out" && ok || bad "inverted stereo: $(cat "$work/h.out")"
else
  bad "sox is not installed (make deps installs it): the poor-fit notes are not tested"
fi
"$cli" fit "$src/samples/three-accents.wav" -o "$work/h.glb" > "$work/h.out" && ! grep -q "^note:" "$work/h.out" &&
  ok || bad "a good fit got a note: $(cat "$work/h.out")"

# Bad input: non-zero exit, one line naming the input and the reason, no output.
expect_error() { # description pattern-in-message input-name-in-message -- args...
  local what=$1 pattern=$2 named=$3
  shift 4
  rm -f "$work"/out.* "$work/out.csv"
  "$cli" "$@" > "$work/stdout" 2> "$work/stderr"
  local rc=$?
  local lines; lines=$(wc -l < "$work/stderr")
  if [ $rc -eq 0 ]; then bad "$what: exit 0"; return; fi
  if [ "$lines" -ne 1 ]; then bad "$what: $lines lines on stderr: $(cat "$work/stderr")"; return; fi
  grep -qF -- "$named" "$work/stderr" || { bad "$what: message does not name $named: $(cat "$work/stderr")"; return; }
  grep -qiE -- "$pattern" "$work/stderr" || { bad "$what: message lacks /$pattern/: $(cat "$work/stderr")"; return; }
  if ls "$work"/out.* > /dev/null 2>&1 || ls "$work"/.out.* > /dev/null 2>&1; then
    bad "$what: left an output file: $(ls -a "$work" | grep out)"; return; fi
  ok
}
printf 'this is not audio\n' > "$work/text.wav"
: > "$work/empty.wav"
mkdir "$work/dir.wav"
expect_error "missing file" "cannot open|no such" "$work/missing.wav" -- fit "$work/missing.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "text file" "not a sound file" "$work/text.wav" -- fit "$work/text.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "empty file" "empty" "$work/empty.wav" -- fit "$work/empty.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "directory" "directory" "$work/dir.wav" -- fit "$work/dir.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "text on stdin" "not a sound file" "standard input" -- fit - -o "$work/out.glb" < "$work/text.wav"
expect_error "bad target" "three numbers" "abc" -- fit "$wav" -o "$work/out.glb" --target abc
expect_error "NaN target" "three numbers" "nan" -- fit "$wav" -o "$work/out.glb" --target nan,0,0
expect_error "target = start" "target is the start" "$wav" -- fit "$wav" -o "$work/out.glb" --start 0,1,0 --target 0,1,0
expect_error "zero duration" "greater than 0" "--duration" -- fit "$wav" -o "$work/out.glb" --duration 0
expect_error "fps 0" "between 1 and 1000" "--fps" -- fit "$wav" -o "$work/out.glb" --fps 0
expect_error "no -o" "^intomo: $wav: no clip named; add -o CLIP.glb \(or .gltf, or .vrm" "$wav" -- fit "$wav"
expect_error "wrong extension" "^intomo: $work/out.obj: the clip's name must end in .glb, .gltf or .vrm .*; for one file write -o $work/out.glb$" "$work/out.obj" -- fit "$wav" -o "$work/out.obj"
expect_error "an empty clip name" "^intomo: -o: the clip's name is empty; write -o CLIP.glb$" "-o" -- fit "$wav" -o ""
expect_error "an option without its value" "^intomo: --fps: no value given; write --fps VALUE or --fps=VALUE" "--fps" -- fit "$wav" -o "$work/out.glb" --fps
expect_error "no INPUT" "^intomo: fit: no INPUT given; add a sound file's path, or - for standard input" "fit" -- fit -o "$work/out.glb"
expect_error "record given an INPUT" "^intomo: $wav: record takes no INPUT, it records from the audio input .*; to fit this file run intomo fit $wav -o CLIP.glb$" "$wav" -- record "$wav" -o "$work/out.glb"
# No voiced sound: the intomo: FILE: reason form, and what to do.
sox -n -r 16000 -b 16 -c 1 "$work/hiss.wav" synth 1.0 whitenoise vol 0.3 2>/dev/null
expect_error "no voiced sound" "^intomo: $work/hiss.wav: no voiced sound found .*; hum or say a vowel for a second, with a pitch from 60 to 800 Hz \(--f0-min, --f0-max\)$" "$work/hiss.wav" -- fit "$work/hiss.wav" -o "$work/out.glb"
expect_error "no voiced sound, another range" "with a pitch from 100 to 400 Hz" "$work/hiss.wav" -- fit "$work/hiss.wav" -o "$work/out.glb" --f0-min 100 --f0-max 400
expect_error "missing output dir" "cannot write" "$work/nodir/out.glb" -- fit "$wav" -o "$work/nodir/out.glb"
cp "$wav" "$work/in.wav"
expect_error "output is the input" "overwrite the input" "$work/in.wav" -- fit "$work/in.wav" -o "$work/out.glb" --csv "$work/in.wav"
cmp -s "$wav" "$work/in.wav" && ok || bad "the input was changed"
expect_error "one file for two outputs" "named by both -o and --csv" "$work/out.glb" -- fit "$wav" -o "$work/out.glb" --csv "$work/out.glb"
expect_error "one file, two spellings" "named by both --report and --plot" "$work/./out.json" -- fit "$wav" -o "$work/out.glb" --report "$work/out.json" --plot "$work/./out.json"
expect_error "the .gltf's .bin as the CSV" "named by both -o .the .bin beside the .gltf. and --csv" "$work/out.bin" -- fit "$wav" -o "$work/out.gltf" --csv "$work/out.bin"
expect_error "contour CSV and plot one file" "named by both -o and --plot" "$work/out.csv" -- contour "$wav" -o "$work/out.csv" --plot "$work/out.csv"
mkdir -p "$work/farm"
expect_error "wrong extension, 'arm' in the path" ".glb, .gltf or .vrm" "$work/farm/out.obj" -- fit "$wav" -o "$work/farm/out.obj"
grep -q -- "--rig none" "$work/stderr" && bad "a wrong extension got the arm's-reach advice: $(cat "$work/stderr")" || ok
expect_error "the .GLTF's .bin as the CSV" "named by both -o .the .bin beside the .gltf. and --csv" "$work/out.bin" -- fit "$wav" -o "$work/out.GLTF" --csv "$work/out.bin"
expect_error "--segments 0" "whole number" "--segments" -- fit "$wav" -o "$work/out.glb" --segments 0
expect_error "--segments 5 on 3 accents" "only 3 peaks" "$src/samples/three-accents.wav" -- fit "$src/samples/three-accents.wav" -o "$work/out.glb" --segments 5
expect_error "--via outside" "via-point" "$wav" -- fit "$wav" -o "$work/out.glb" --via 0.5,99
expect_error "--via garbage" "T1,T2" "--via" -- fit "$wav" -o "$work/out.glb" --via 0.5,,1
expect_error "--k garbage" "area, free" "--k" -- fit "$wav" -o "$work/out.glb" --k -3
expect_error "plot in missing dir" "cannot write" "$work/nodir/out.svg" -- fit "$wav" -o "$work/out.glb" --plot "$work/nodir/out.svg" --report "$work/out.json"
expect_error "contour plot in missing dir" "cannot write" "$work/nodir/c.svg" -- contour "$wav" -o "$work/out.csv" --plot "$work/nodir/c.svg"
expect_error "target beyond the arm" "beyond the arm's reach" "$wav" -- fit "$wav" -o "$work/out.glb" --target 0,1,1
expect_error "bad arm" "upper arm" "--upper-arm" -- fit "$wav" -o "$work/out.glb" --upper-arm 5
expect_error "bad rig" "body or none" "--rig" -- fit "$wav" -o "$work/out.glb" --rig legs
expect_error "bad pose" "body or arm" "--pose" -- fit "$wav" -o "$work/out.glb" --pose legs
expect_error "--max-duration" "longer than the 1 s limit" "$wav" -- fit "$wav" -o "$work/out.glb" --max-duration 1
expect_error "a flag given a value" "not an option that takes a value" "--free-end=1" -- fit "$wav" -o "$work/out.glb" --free-end=1
expect_error "--fps=0" "between 1 and 1000" "--fps" -- fit "$wav" -o "$work/out.glb" --fps=0
expect_error "unknown option" "unknown option" "--bogus" -- fit "$wav" -o "$work/out.glb" --bogus
expect_error "unknown command" "unknown command" "frobnicate" -- frobnicate "$wav"

# Characters: each test character reaches with its own arm; the report names
# the joints; the animation's name is unique; a VRM stays a VRM.
chars="$src/tests/data/characters"
for pair in RiggedFigure.glb:arm_joint_R_1 debug_robot.vrm:upper_arm.R EmissionMigration_v0.106.0.vrm:Character1_RightArm; do
  file=${pair%%:*} upper=${pair##*:}
  "$cli" fit "$wav" --character "$chars/$file" -o "$work/ch.glb" --csv "$work/ch.csv" \
      --report "$work/ch.json" -q && ok || bad "--character $file"
  node -e 'const j = JSON.parse(require("fs").readFileSync(process.argv[1]));
    const c = j.character;
    if (!c || c.arm.upper !== process.argv[2] || c.animation !== "Reach" || !(c.upper_arm_m > 0)) process.exit(1);' \
    "$work/ch.json" "$upper" && ok || bad "$file: the report's character: $(grep -A12 '"character"' "$work/ch.json")"
  # The clip holds the character's nodes plus an animation Reach that keys
  # every joint (rotation, translation and scale of each skin's joint).
  node -e 'const fs = require("fs"); const b = fs.readFileSync(process.argv[1]);
    const j = JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)).toString());
    const o = fs.readFileSync(process.argv[2]);
    const k = o.readUInt32LE(0) === 0x46546C67 ? JSON.parse(o.subarray(20, 20 + o.readUInt32LE(12)).toString()) : null;
    const a = j.animations[j.animations.length - 1];
    if (a.name !== "Reach") process.exit(1);
    const keyed = new Set(a.channels.map(c => c.target.node + "/" + c.target.path));
    for (const s of j.skins || []) for (const n of s.joints)
      for (const p of ["rotation", "translation", "scale"]) if (!keyed.has(n + "/" + p)) process.exit(3);
    if (a.channels.length < 6) process.exit(4);
    if (k && (j.nodes.length !== k.nodes.length || (j.skins || []).length !== (k.skins || []).length ||
        (j.animations.length !== (k.animations || []).length + 1))) process.exit(2);' \
    "$work/ch.glb" "$chars/$file" && ok || bad "$file: the clip is not the character plus Reach keying every joint (rc $?)"
  # --pose arm: the upper arm and the forearm's rotations only.
  "$cli" fit "$wav" --character "$chars/$file" -o "$work/ch-arm.glb" --pose arm -q &&
  node -e 'const fs = require("fs"); const b = fs.readFileSync(process.argv[1]);
    const j = JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)).toString());
    const a = j.animations[j.animations.length - 1];
    if (a.channels.length !== 2 || a.channels.some(c => c.target.path !== "rotation")) process.exit(1);' \
    "$work/ch-arm.glb" && ok || bad "$file: --pose arm did not key the arm alone"
done
"$cli" fit "$wav" --character "$chars/debug_robot.vrm" --arm left -o "$work/left.vrm" --report "$work/left.json" -q &&
  grep -q '"upper": "upper_arm.L"' "$work/left.json" && ok || bad "--arm left on the robot: $(grep -A6 '"arm"' "$work/left.json")"
"$cli" fit "$wav" --character "$chars/RiggedFigure.glb" --animation "" -o "$work/a.glb" 2>"$work/stderr" &&
  bad "--animation with an empty name accepted" || ok
# RiggedFigure has an animation of its own without a name; one named Reach
# already makes the next Reach.1.
"$cli" fit "$wav" --character "$work/left.vrm" -o "$work/left2.vrm" --report "$work/left2.json" -q &&
  grep -q '"animation": "Reach.1"' "$work/left2.json" && ok || bad "a second Reach is not Reach.1: $(grep animation "$work/left2.json")"
# The built-in figure's hand ends beside the cup, not in it: the cup's axis
# is at least its radius plus the hand's from the hand's last position.
"$cli" fit "$wav" -o "$work/cup.glb" --csv "$work/cup.csv" -q &&
  node -e 'const fs = require("fs"); const b = fs.readFileSync(process.argv[1]);
    const j = JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)).toString());
    const cup = j.nodes.find(n => n.name === "intomo Cup").translation;
    const rows = fs.readFileSync(process.argv[2], "utf8").trim().split("\n");
    const end = rows[rows.length - 1].split(",").slice(2, 5).map(Number);
    const level = Math.hypot(cup[0] - end[0], cup[2] - end[2]);
    if (!(level >= 0.04 + 0.02)) { console.error("cup axis " + level + " m from the hand"); process.exit(1); }' \
    "$work/cup.glb" "$work/cup.csv" && ok || bad "the hand ends inside the cup"
# Markers only when asked for: the start, target, via-points and path.
"$cli" fit "$src/samples/three-accents.wav" --character "$chars/RiggedFigure.glb" -o "$work/mk.glb" --markers -q &&
  node -e 'const b = require("fs").readFileSync(process.argv[1]);
    const j = JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)).toString());
    const names = j.nodes.map(n => n.name);
    const roots = j.scenes[j.scene || 0].nodes.map(i => j.nodes[i].name);
    for (const n of ["intomo Start", "intomo Target", "intomo Via0", "intomo Via1", "intomo Path"])
      if (!names.includes(n) || !roots.includes(n)) process.exit(1);' "$work/mk.glb" && ok ||
  bad "--markers: the marker nodes are missing"
"$cli" fit "$wav" --character "$chars/RiggedFigure.glb" -o "$work/mk.glb" -q &&
  ! grep -q "intomo Target" "$work/mk.glb" && ok || bad "markers without --markers"
expect_error "--markers without a character" "need --character" "--markers" -- fit "$wav" -o "$work/out.glb" --markers
expect_error "--rig with a character" "built-in" "--character" -- fit "$wav" --character "$chars/debug_robot.vrm" -o "$work/out.glb" --rig none
expect_error "--arm without a character" "need --character" "--arm" -- fit "$wav" -o "$work/out.glb" --arm left
expect_error ".vrm from a plain glTF" "needs a VRM character" "$work/out.vrm" -- fit "$wav" --character "$chars/RiggedFigure.glb" -o "$work/out.vrm"
expect_error "a character that is not glTF" "not glTF" "$wav" -- fit "$wav" --character "$wav" -o "$work/out.glb"
expect_error "a target out of the character's reach" "beyond the arm's reach" "$wav" -- fit "$wav" --character "$chars/debug_robot.vrm" -o "$work/out.glb" --target 0,1,3

# The preview page (--html): written with the clip, on the figure and on a
# character; its path refused like the other outputs'.
"$cli" fit "$wav" -o "$work/pv.glb" --csv "$work/pv.csv" --html "$work/pv.html" > "$work/pv.out" &&
  head -c 15 "$work/pv.html" | grep -q '<!DOCTYPE html>' && grep -q "wrote $work/pv.glb, $work/pv.csv, $work/pv.html" "$work/pv.out" &&
  ok || bad "--html: no page, or the summary does not name it: $(cat "$work/pv.out")"
"$cli" fit "$wav" --character "$chars/RiggedFigure.glb" -o "$work/pvc.glb" --html "$work/pvc.html" -q &&
  grep -q '"character":true' "$work/pvc.html" && ok || bad "--html with a character"
expect_error "--html in a missing directory" "cannot write" "$work/nodir/out.html" -- fit "$wav" -o "$work/out.glb" --html "$work/nodir/out.html"
expect_error "--html and --plot one file" "named by both --plot and --html" "$work/out.svg" -- fit "$wav" -o "$work/out.glb" --plot "$work/out.svg" --html "$work/out.svg"
expect_error "--html as the clip" "named by both -o and --html" "$work/out.glb" -- fit "$wav" -o "$work/out.glb" --html "$work/out.glb"
expect_error "--html over the input" "overwrite the input" "$work/in.wav" -- fit "$work/in.wav" -o "$work/out.glb" --html "$work/in.wav"
expect_error "--html with contour" "^intomo: --html is for intomo fit and record, not intomo contour" "--html" -- contour "$wav" -o "$work/out.csv" --html "$work/out.html"

# A failing run leaves an earlier clip as it was.
"$cli" fit "$wav" -o "$work/keep.glb" -q
cp "$work/keep.glb" "$work/keep.before"
"$cli" fit "$work/text.wav" -o "$work/keep.glb" 2>/dev/null && bad "text input accepted"
cmp -s "$work/keep.glb" "$work/keep.before" && ok || bad "failed run changed an existing clip"
"$cli" fit "$wav" -o "$work/keep.glb" --csv "$work/nodir/x.csv" 2>/dev/null && bad "csv in missing dir accepted"
cmp -s "$work/keep.glb" "$work/keep.before" && ok || bad "a failed CSV write changed the clip"
ls -a "$work" | grep -q '\.intomo-' && bad "temporary files left: $(ls -a "$work" | grep intomo-)" || ok

summary
