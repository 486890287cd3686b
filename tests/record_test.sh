#!/usr/bin/env bash
# intomo record without a microphone: ALSA's file plugin makes capture devices
# out of raw audio (in a temporary HOME's .asoundrc). "voice" reads a regular
# file, as fast as intomo asks; "paced" reads a FIFO that a feeder fills at the
# audio's own byte rate, so a take lasts as long as the voice (for Ctrl-C and
# the interactive loop, driven in tmux).
#
# usage: bash record_test.sh INTOMO_CLI SOURCE_DIR BUILD_DIR
set -u
if [ $# -ne 3 ]; then
  echo "usage: bash record_test.sh INTOMO_CLI SOURCE_DIR BUILD_DIR" >&2
  exit 2
fi
cli=$(realpath "$1")
src=$(realpath "$2")
build=$(realpath "$3")
tmp=$(mktemp -d "$build/record.XXXXXX") || { echo "record: cannot mktemp" >&2; exit 1; }
passed=0
failed=0
feeder_pid=
session="intomo-record-$$"
cleanup() {
  [ -n "$feeder_pid" ] && kill "$feeder_pid" 2>/dev/null
  tmux kill-session -t "$session" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT

ok() { passed=$((passed + 1)); echo "ok   $1"; }
bad() { failed=$((failed + 1)); echo "FAIL $1"; }
check() { if eval "$2"; then ok "$1"; else bad "$1"; fi; }

rate=44100
# Two homes: PortAudio opens every ALSA device when it starts, and opening a
# FIFO waits for its writer, so the paced device is only in the home whose
# runs have a feeder.
file_home=$tmp/home-file
paced_home=$tmp/home-paced
mkdir -p "$file_home" "$paced_home"
export HOME=$file_home
# The voice: a bundled sample at 44.1 kHz, 16-bit mono; fed with 0.6 s of
# silence before it and 2 s after (the take stops at the silence).
sox "$src/samples/three-accents.wav" -r $rate -b 16 -e signed -c 1 "$tmp/voice.wav" || exit 1
sox "$tmp/voice.wav" -t raw "$tmp/voice.raw" pad 0.6 2.0 || exit 1
# The paced feed: the voice, then 1.5 s of silence, over and over.
sox "$tmp/voice.wav" -t raw "$tmp/loop.raw" pad 0.3 1.5 || exit 1
mkfifo "$tmp/paced.fifo"
# The same voice clipped (18 dB too loud) and quiet (peak near -40 dBFS).
sox "$tmp/voice.wav" -t raw "$tmp/loud.raw" gain 18 pad 0.6 2.0 2>/dev/null || exit 1
sox "$tmp/voice.wav" -t raw "$tmp/quiet.raw" gain -n -40 pad 0.6 2.0 || exit 1
cat >"$file_home/.asoundrc" <<EOF
pcm.voice { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/voice.raw"; format "raw"; }
pcm.loud { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/loud.raw"; format "raw"; }
pcm.quiet { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/quiet.raw"; format "raw"; }
pcm.gone { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/no-such-file.raw"; format "raw"; }
EOF
cat >"$paced_home/.asoundrc" <<EOF
pcm.paced { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/paced.fifo"; format "raw"; }
EOF

# Feeds RAW into the FIFO at the audio's byte rate, over and over.
start_feeder() {
  python3 "$src/tests/paced_feeder.py" "$tmp/paced.fifo" "$1" $rate &
  feeder_pid=$!
}
stop_feeder() {
  [ -n "$feeder_pid" ] && kill "$feeder_pid" 2>/dev/null
  wait "$feeder_pid" 2>/dev/null
  feeder_pid=
}

# Is A (raw 16-bit) a contiguous slice of B that holds every sample of B
# louder than digital silence? Prints why not.
slice_check() {
  python3 - "$1" "$2" <<'EOF'
import sys
kept, fed = open(sys.argv[1], "rb").read(), open(sys.argv[2], "rb").read()
def samples(raw):
    return [int.from_bytes(raw[i:i + 2], "little", signed=True) for i in range(0, len(raw), 2)]
kept_samples, fed_samples = samples(kept), samples(fed)
loud_kept = [i for i, x in enumerate(kept_samples) if x != 0]
loud_fed = [i for i, x in enumerate(fed_samples) if x != 0]
if not loud_kept:
    sys.exit("the kept take is silent")
at = loud_fed[0] - loud_kept[0]  # where the kept take starts in the fed audio
if at < 0 or fed_samples[at:at + len(kept_samples)] != kept_samples:
    sys.exit("the kept take is not the fed audio")
if loud_fed[-1] >= at + len(kept_samples):
    sys.exit("the kept take cuts the voice")
if len(kept) >= len(fed):
    sys.exit("the silence was not trimmed")
EOF
}

# Field of a report (python: dotted path).
report_field() {
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval('d' + sys.argv[2]))" "$1" "$2"
}

# --- devices -----------------------------------------------------------------
timeout 60 "$cli" record --list-devices >"$tmp/list.txt" 2>"$tmp/list.err"
check "--list-devices exits 0" '[ $? -eq 0 ]'
check "--list-devices names the file-plugin device" 'grep -qw voice "$tmp/list.txt"'
check "--list-devices: no library chatter on standard error" '[ ! -s "$tmp/list.err" ]'

# --- one take without a terminal --------------------------------------------
mkdir -p "$tmp/one"
timeout 60 "$cli" record --device voice -o "$tmp/one/clip.glb" --csv "$tmp/one/clip.csv" \
  --report "$tmp/one/clip.json" --plot "$tmp/one/clip.svg" --html "$tmp/one/clip.html" \
  </dev/null >"$tmp/one.out" 2>"$tmp/one.err"
rc=$?
check "record (no terminal) exits 0" '[ $rc -eq 0 ]'
check "no library chatter on standard error (ALSA, JACK, PortAudio)" '[ ! -s "$tmp/one.err" ]'
[ -s "$tmp/one.err" ] && sed 's/^/    stderr: /' "$tmp/one.err" | head -5
check "the take is kept beside the clip as clip.wav" '[ -s "$tmp/one/clip.wav" ] && [ -s "$tmp/one/clip.glb" ]'
check "csv, report and plot written" '[ -s "$tmp/one/clip.csv" ] && [ -s "$tmp/one/clip.json" ] && [ -s "$tmp/one/clip.svg" ]'
check "the preview page written (--html), with the take's voice" \
  'head -c 15 "$tmp/one/clip.html" | grep -q "<!DOCTYPE html>" && grep -q "\"mime\":\"audio/ogg\"" "$tmp/one/clip.html"'
check "the summary names the device and the kept audio" \
  'grep -q "recording from \"voice\"" "$tmp/one.out" && grep -q "kept $tmp/one/clip.wav" "$tmp/one.out"'
sox "$tmp/one/clip.wav" -t raw "$tmp/one/kept.raw" 2>/dev/null
why=$(slice_check "$tmp/one/kept.raw" "$tmp/voice.raw" 2>&1)
check "the kept take is the fed audio, silence trimmed (${why:-exact})" '[ -z "$why" ]'
check "the kept take is 16-bit mono at $rate Hz" \
  '[ "$(soxi -r "$tmp/one/clip.wav")" = $rate ] && [ "$(soxi -c "$tmp/one/clip.wav")" = 1 ] && [ "$(soxi -b "$tmp/one/clip.wav")" = 16 ]'

# The take fits as its file does: the same motion, to the byte.
"$cli" fit "$tmp/one/clip.wav" -o "$tmp/one/file.glb" --csv "$tmp/one/file.csv" -q
check "fitting the kept clip.wav gives the take's motion exactly" 'cmp -s "$tmp/one/clip.csv" "$tmp/one/file.csv"'
# ... and as the same voice fitted from the original file.
"$cli" fit "$tmp/voice.wav" -o "$tmp/one/orig.glb" --report "$tmp/one/orig.json" -q
seg_take=$(report_field "$tmp/one/clip.json" "['fit']['segment_count']" 2>/dev/null)
seg_file=$(report_field "$tmp/one/orig.json" "['fit']['segment_count']" 2>/dev/null)
r2_take=$(report_field "$tmp/one/clip.json" "['fit']['r_squared']" 2>/dev/null)
r2_file=$(report_field "$tmp/one/orig.json" "['fit']['r_squared']" 2>/dev/null)
dur_take=$(report_field "$tmp/one/clip.json" "['fit']['duration_s']" 2>/dev/null)
dur_file=$(report_field "$tmp/one/orig.json" "['fit']['duration_s']" 2>/dev/null)
check "the take fits as the voice's own file: $seg_take vs $seg_file segments, R^2 $r2_take vs $r2_file, $dur_take vs $dur_file s" \
  '[ -n "$seg_take" ] && [ "$seg_take" = "$seg_file" ] && awk -v a="$r2_take" -v b="$r2_file" -v c="$dur_take" -v d="$dur_file" "BEGIN { exit !((a - b) < 0.01 && (b - a) < 0.01 && (c - d) < 0.03 && (d - c) < 0.03) }"'

# A second run never overwrites the first take: it is take 2.
sum_before=$(cat "$tmp/one/clip.glb" "$tmp/one/clip.wav" "$tmp/one/clip.csv" "$tmp/one/clip.html" | sha256sum)
timeout 60 "$cli" record --device voice -o "$tmp/one/clip.glb" --csv "$tmp/one/clip.csv" \
  --html "$tmp/one/clip.html" -q </dev/null 2>"$tmp/two.err"
check "a second run writes the next numbered set (clip-2.glb, clip-2.wav, clip-2.csv, clip-2.html)" \
  '[ -s "$tmp/one/clip-2.glb" ] && [ -s "$tmp/one/clip-2.wav" ] && [ -s "$tmp/one/clip-2.csv" ] && [ -s "$tmp/one/clip-2.html" ]'
check "and leaves take 1 as it was" \
  '[ "$(cat "$tmp/one/clip.glb" "$tmp/one/clip.wav" "$tmp/one/clip.csv" "$tmp/one/clip.html" | sha256sum)" = "$sum_before" ]'

# A .gltf take set includes its .bin; a character's clip is that character.
mkdir -p "$tmp/gltf"
timeout 60 "$cli" record --device voice -o "$tmp/gltf/c.gltf" -q </dev/null 2>/dev/null
timeout 60 "$cli" record --device voice -o "$tmp/gltf/c.gltf" -q </dev/null 2>/dev/null
check ".gltf takes: c.gltf + c.bin + c.wav, then c-2.gltf + c-2.bin + c-2.wav" \
  '[ "$(ls "$tmp/gltf" | tr "\n" " ")" = "c-2.bin c-2.gltf c-2.wav c.bin c.gltf c.wav " ] && grep -q "\"c-2.bin\"" "$tmp/gltf/c-2.gltf"'
character=$src/tests/data/characters/RiggedFigure.glb
if [ -f "$character" ]; then
  timeout 60 "$cli" record --device voice --character "$character" -o "$tmp/gltf/hero.glb" \
    --report "$tmp/gltf/hero.json" -q </dev/null 2>"$tmp/hero.err"
  check "record --character poses the user's character" \
    '[ -s "$tmp/gltf/hero.glb" ] && [ -s "$tmp/gltf/hero.wav" ] && grep -q "\"character\"" "$tmp/gltf/hero.json"'
fi

# --- the take's level -----------------------------------------------------------
mkdir -p "$tmp/level"
timeout 60 "$cli" record --device loud -o "$tmp/level/loud.glb" </dev/null >"$tmp/loud.out" 2>&1
check "a clipped take is fitted with a note to move back or lower the gain" \
  'grep -q "note: the voice clipped" "$tmp/loud.out" && [ -s "$tmp/level/loud.glb" ]'
timeout 60 "$cli" record --device quiet -o "$tmp/level/quiet.glb" </dev/null >"$tmp/quiet.out" 2>&1
check "a quiet take gets a note to come closer or raise the gain" \
  'grep -q "note: the take is quiet" "$tmp/quiet.out"'
check "the level notes are for those takes only" '! grep -q "note: the" "$tmp/one.out"'

# --- refusals: one line, exit 1, nothing written ---------------------------
refuse() { # NAME EXPECTED-TEXT ARGS...
  local name=$1 text=$2
  shift 2
  rm -rf "$tmp/refuse"
  mkdir -p "$tmp/refuse"
  timeout 60 "$cli" record "$@" </dev/null >/dev/null 2>"$tmp/refuse.err"
  local rc=$?
  check "$name: exit 1, one line naming it, no file" \
    '[ $rc -eq 1 ] && [ "$(wc -l <"$tmp/refuse.err")" -eq 1 ] && grep -q -- "$text" "$tmp/refuse.err" && [ -z "$(ls -A "$tmp/refuse")" ]'
  [ $rc -eq 1 ] || echo "    rc $rc: $(head -2 "$tmp/refuse.err")"
}
refuse "an unknown device" "no-such-mic" --device no-such-mic -o "$tmp/refuse/c.glb"
refuse "a device index that is not there" "--device 99" --device 99 -o "$tmp/refuse/c.glb"
refuse "a device that cannot open" "gone" --device gone -o "$tmp/refuse/c.glb"
refuse "no clip named" "no clip named" --device voice
refuse "an input file given to record" "record takes no INPUT" "$tmp/voice.wav" -o "$tmp/refuse/c.glb"
refuse "a bad --rate" "--rate" --device voice --rate 1234.5 -o "$tmp/refuse/c.glb"
refuse "a bad --seconds" "--seconds" --device voice --seconds 0 -o "$tmp/refuse/c.glb"
"$cli" fit "$tmp/voice.wav" --device voice -o "$tmp/refuse/c.glb" 2>"$tmp/refuse.err"
check "fit refuses record's options" '[ $? -eq 1 ] && grep -q "for intomo record" "$tmp/refuse.err"'
refuse "a clip in a directory that does not exist (before the take, not after)" "cannot write in" \
  --device voice -o "$tmp/refuse/no/such/dir/c.glb"
refuse "a plot in a directory that does not exist" "cannot write in" \
  --device voice -o "$tmp/refuse/c.glb" --plot "$tmp/refuse/nowhere/c.svg"
refuse "an output named .wav that the take's audio takes" "the take's audio is written there" \
  --device voice -o "$tmp/refuse/c.glb" --csv "$tmp/refuse/c.wav"

# --- --seconds ends a take -----------------------------------------------------
mkdir -p "$tmp/sec"
start_feeder "$tmp/loop.raw"
HOME=$paced_home timeout 60 "$cli" record --device paced --seconds 1.2 --stop-silence 0 -o "$tmp/sec/clip.glb" -q </dev/null 2>"$tmp/sec.err"
rc=$?
stop_feeder
len=$(soxi -D "$tmp/sec/clip.wav" 2>/dev/null || echo 0)
check "--seconds 1.2 ends the take at 1.2 s ($len s kept, exit $rc)" \
  'awk -v l="$len" "BEGIN { exit !(l > 0.5 && l <= 1.2001) }"'

# --- Ctrl-C ends a take and keeps it; a second stops at once -----------------
# (timeout --foreground: without it timeout signals its process group as well,
# and intomo would see two Ctrl-C.)
mkdir -p "$tmp/int"
start_feeder "$tmp/loop.raw"
HOME=$paced_home timeout --foreground 60 "$cli" record --device paced --stop-silence 0 -o "$tmp/int/clip.glb" --csv "$tmp/int/clip.csv" \
  </dev/null >"$tmp/int.out" 2>"$tmp/int.err" &
pid=$!
sleep 1.8
kill -INT $pid
wait $pid
rc=$?
stop_feeder
len=$(soxi -D "$tmp/int/clip.wav" 2>/dev/null || echo 0)
check "Ctrl-C ends the take as Enter does: exit 0, the take kept ($len s) and fitted" \
  '[ $rc -eq 0 ] && [ -s "$tmp/int/clip.glb" ] && [ -s "$tmp/int/clip.csv" ] && awk -v l="$len" "BEGIN { exit !(l > 0.8 && l < 2.5) }"'
check "Ctrl-C: no chatter on standard error" '[ ! -s "$tmp/int.err" ]'

# A Ctrl-C while a take is fitted (here a 3-minute take, read at once from
# the file device, whose analysis takes a while) stops at once: exit 130,
# the take's audio kept, no clip and no temporary file.
mkdir -p "$tmp/int2"
for i in $(seq 1 80); do cat "$tmp/voice.raw"; done >"$tmp/long.raw"
sed "s|$tmp/voice.raw|$tmp/long.raw|; s|pcm.voice|pcm.long|" "$file_home/.asoundrc" >"$tmp/long.asoundrc"
mkdir -p "$tmp/home-long" && grep "pcm.long" "$tmp/long.asoundrc" >"$tmp/home-long/.asoundrc"
HOME=$tmp/home-long timeout --foreground 120 "$cli" record --device long --seconds 200 --stop-silence 0 \
  -o "$tmp/int2/clip.glb" </dev/null >"$tmp/int2.out" 2>"$tmp/int2.err" &
pid=$!
for i in $(seq 1 600); do [ -e "$tmp/int2/clip.wav" ] && break; sleep 0.01; done
kill -INT $pid
wait $pid
rc=$?
check "Ctrl-C while the take is fitted stops at once (exit 130), the audio kept, nothing else written" \
  '[ $rc -eq 130 ] && [ -s "$tmp/int2/clip.wav" ] && [ "$(ls "$tmp/int2")" = clip.wav ]'
check "and says so in one line" 'grep -q "stopped; the take.s audio is kept in $tmp/int2/clip.wav" "$tmp/int2.err" && [ "$(grep -c . "$tmp/int2.err")" -eq 1 ]'
[ $rc -eq 130 ] || { echo "    rc $rc"; sed 's/^/    /' "$tmp/int2.out" "$tmp/int2.err"; ls "$tmp/int2"; }

# --- the interactive loop, in a real terminal (tmux) -------------------------
mkdir -p "$tmp/tty"
echo "someone else's file" >"$tmp/tty/clip-2.glb"
start_feeder "$tmp/loop.raw"
tmux -f /dev/null new-session -d -s "$session" -x 150 -y 40 \
  "HOME='$paced_home' '$cli' record --device paced -o '$tmp/tty/clip.glb' --csv '$tmp/tty/clip.csv'; echo \"exit=\$?\" >'$tmp/tty/done'; sleep 30"
pane() { tmux capture-pane -p -t "$session" -S -200 2>/dev/null; }
# Waits up to $2 s for text $1 to appear $3 times in the pane.
wait_for() {
  local i
  for i in $(seq 1 $(($2 * 10))); do
    [ "$(pane | grep -c -- "$1")" -ge "${3:-1}" ] && return 0
    sleep 0.1
  done
  return 1
}
meter_seen=0
for i in $(seq 1 100); do
  if pane | grep -q "dBFS"; then meter_seen=1; break; fi
  sleep 0.05
done
check "the level meter shows while recording" '[ $meter_seen -eq 1 ]'
levels=$(for i in $(seq 1 10); do pane | grep -o "[-0-9]* dBFS" | tail -1; sleep 0.1; done | sort -u | wc -l)
check "the meter moves ($levels different levels in a second)" '[ "$levels" -ge 2 ]'
wait_for "r: record again" 20 1
check "take 1 ends at silence and asks what next" '[ $? -eq 0 ]'
tmux send-keys -t "$session" r
wait_for "r: record again" 20 2
check "r records take 2, which is compared with take 1" '[ $? -eq 0 ] && pane | grep -q "against take 1"'
tmux send-keys -t "$session" r
wait_for "r: record again" 20 3
check "r records take 3" '[ $? -eq 0 ]'
tmux send-keys -t "$session" Enter
for i in $(seq 1 100); do [ -e "$tmp/tty/done" ] && break; sleep 0.1; done
stop_feeder
check "Enter keeps and quits (exit 0)" 'grep -q "exit=0" "$tmp/tty/done" 2>/dev/null'
check "three takes kept, numbered around the existing clip-2.glb: clip, clip-3, clip-4" \
  '[ -s "$tmp/tty/clip.glb" ] && [ -s "$tmp/tty/clip-3.glb" ] && [ -s "$tmp/tty/clip-4.glb" ] && [ -s "$tmp/tty/clip.wav" ] && [ -s "$tmp/tty/clip-3.wav" ] && [ -s "$tmp/tty/clip-4.wav" ] && [ -s "$tmp/tty/clip-4.csv" ] && [ ! -e "$tmp/tty/clip-5.glb" ]'
check "none overwritten: clip-2.glb is still someone else's" \
  '[ "$(cat "$tmp/tty/clip-2.glb")" = "someone else'"'"'s file" ]'
check "the terminal shows no library chatter" '! pane | grep -q -E "ALSA lib|jack|Jack|PortAudio"'
if [ $failed -gt 0 ]; then echo "--- the pane:"; pane | tail -30; fi
tmux kill-session -t "$session" 2>/dev/null

echo "record: $passed passed, $failed failed"
[ $failed -eq 0 ]
