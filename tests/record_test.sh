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
# The terminal sessions run in a tmux server of the test's own (its own
# socket), kept alive between them by an idle session: a server that exits
# when its last session is killed races the next one's start.
# (Its socket is in the test's folder, removed with it.)
socket="intomo-record-$$"
session=take
tm() { TMUX_TMPDIR=$tmp tmux -L "$socket" -f /dev/null "$@"; }
cleanup() {
  [ -n "$feeder_pid" ] && kill "$feeder_pid" 2>/dev/null
  tm kill-server 2>/dev/null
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
# The paced feed: the voice, then 1.5 s of silence, over and over; and the
# voice alone, over and over (a take of it hears voice wherever it starts).
sox "$tmp/voice.wav" -t raw "$tmp/loop.raw" pad 0.3 1.5 || exit 1
sox "$tmp/voice.wav" -t raw "$tmp/hum.raw" || exit 1
mkfifo "$tmp/paced.fifo"
# A take that starts in the middle of a voice: 1.1 s of it (cut from the
# voice's middle), 3 s of silence, the whole voice, 2 s of silence.
sox "$tmp/voice.wav" "$tmp/mid1.wav" trim 1.0 1.1 || exit 1
sox -n -r $rate -b 16 -e signed -c 1 "$tmp/gap.wav" trim 0 3.0 || exit 1
sox "$tmp/mid1.wav" "$tmp/gap.wav" "$tmp/voice.wav" -t raw "$tmp/mid.raw" pad 0 2.0 || exit 1
sox "$tmp/mid1.wav" -t raw "$tmp/mid1.raw" || exit 1
# Silence (digital, all zeros), for the meter with no voice.
head -c $((2 * rate * 10)) /dev/zero >"$tmp/silence.raw"
# The same voice clipped (18 dB too loud) and quiet (peak near -40 dBFS).
sox "$tmp/voice.wav" -t raw "$tmp/loud.raw" gain 18 pad 0.6 2.0 2>/dev/null || exit 1
sox "$tmp/voice.wav" -t raw "$tmp/quiet.raw" gain -n -40 pad 0.6 2.0 || exit 1
cat >"$file_home/.asoundrc" <<EOF
pcm.voice { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/voice.raw"; format "raw"; }
pcm.loud { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/loud.raw"; format "raw"; }
pcm.quiet { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/quiet.raw"; format "raw"; }
pcm.gone { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/no-such-file.raw"; format "raw"; }
pcm.mid { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/mid.raw"; format "raw"; }
EOF
cat >"$paced_home/.asoundrc" <<EOF
pcm.paced { type file; slave.pcm "null"; file "/dev/null"; infile "$tmp/paced.fifo"; format "raw"; }
EOF

# Feeds RAW into the FIFO at the audio's byte rate, over and over.
start_feeder() {
  rm -f "$tmp/feeder.started"
  python3 "$src/tests/paced_feeder.py" "$tmp/paced.fifo" "$1" $rate "$tmp/feeder.started" &
  feeder_pid=$!
}
# Waits (up to 30 s) until intomo has opened the paced device: a loaded
# machine (the sanitizer build) can take over a second to get there.
wait_feeder_started() {
  local i
  for i in $(seq 1 300); do [ -e "$tmp/feeder.started" ] && return 0; sleep 0.1; done
  return 1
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
# (Under AddressSanitizer, LeakSanitizer's exit-time scan crashes once
# PortAudio has probed every host API for the list ("Tracer caught signal
# 11", nothing printed): the leak check is off for this one run; the takes
# below, from one device each, keep it.)
ASAN_OPTIONS="${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}detect_leaks=0" \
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
check "the summary names the device and the kept files" \
  'grep -q "Recording from \"voice\"" "$tmp/one.out" && grep -q "^kept $tmp/one/clip.wav, $tmp/one/clip.glb, $tmp/one/clip.csv" "$tmp/one.out"'
check "one line says how long the take was and why it ended" \
  'grep -Eq "^take 1: [0-9.]+ s recorded, ended after 1 s of silence; [0-9.]+ s kept around the voice$" "$tmp/one.out"'
check "without a terminal: no meter, no keys line, and the session's end said" \
  '! grep -q "dBFS  " "$tmp/one.out" && ! grep -q "r or Enter" "$tmp/one.out" && tail -1 "$tmp/one.out" | grep -q "^kept 1 take: $tmp/one/clip.glb$"'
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

# -v says how long the take took from its end to the clip on disk
# (bench/record_latency.sh reads that line).
timeout 60 "$cli" record --device voice -v -o "$tmp/one/verbose.glb" </dev/null >"$tmp/v.out" 2>/dev/null
check "-v says the end of the take to the clip on disk in ms" 'grep -Eq "^end of take to clip on disk: [0-9]+\.[0-9] ms$" "$tmp/v.out"'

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
check "fit refuses record's options" '[ $? -eq 1 ] && grep -q "is for intomo record, not intomo fit" "$tmp/refuse.err"'
refuse "a clip in a directory that does not exist (before the take, not after)" "cannot write in" \
  --device voice -o "$tmp/refuse/no/such/dir/c.glb"
refuse "a plot in a directory that does not exist" "cannot write in" \
  --device voice -o "$tmp/refuse/c.glb" --plot "$tmp/refuse/nowhere/c.svg"
refuse "an output named .wav that the take's audio takes" "the take's audio is written there" \
  --device voice -o "$tmp/refuse/c.glb" --csv "$tmp/refuse/c.wav"

# --- a take that starts in the middle of a voice ends at the silence after it --
mkdir -p "$tmp/mid"
timeout 60 "$cli" record --device mid -o "$tmp/mid/clip.glb" </dev/null >"$tmp/mid.out" 2>"$tmp/mid.err"
rc=$?
recorded=$(sed -n 's/^take 1: \([0-9.]*\) s recorded, ended after 1 s of silence.*/\1/p' "$tmp/mid.out")
check "a take that starts mid-voice ends 1 to 1.5 s after that voice's 1.1 s (${recorded:-?} s recorded), exit $rc" \
  '[ $rc -eq 0 ] && [ -n "$recorded" ] && awk -v r="$recorded" "BEGIN { exit !(r >= 2.0 && r <= 1.1 + 1.5) }"'
sox "$tmp/mid/clip.wav" -t raw "$tmp/mid/kept.raw" 2>/dev/null
check "and keeps that voice, not the next one" \
  'head -c $(stat -c %s "$tmp/mid1.raw") "$tmp/mid/kept.raw" | cmp -s - "$tmp/mid1.raw" && [ $(stat -c %s "$tmp/mid/kept.raw") -le $((2 * (rate * 135 / 100))) ]'

# --- --seconds ends a take -----------------------------------------------------
mkdir -p "$tmp/sec"
start_feeder "$tmp/hum.raw"
HOME=$paced_home timeout 60 "$cli" record --device paced --seconds 1.2 --stop-silence 0 -o "$tmp/sec/clip.glb" </dev/null >"$tmp/sec.out" 2>"$tmp/sec.err"
rc=$?
stop_feeder
len=$(soxi -D "$tmp/sec/clip.wav" 2>/dev/null || echo 0)
check "--seconds 1.2 ends the take at 1.2 s ($len s kept, exit $rc) and says so" \
  'awk -v l="$len" "BEGIN { exit !(l > 0.5 && l <= 1.2001) }" && grep -q "^take 1: 1.2 s recorded, ended at the 1.2 s limit (--seconds)" "$tmp/sec.out"'

# --- Ctrl-C ends a take and keeps it; a second quits ---------------------------
# (timeout --foreground: without it timeout signals its process group as well,
# and intomo would see two Ctrl-C.)
mkdir -p "$tmp/int"
start_feeder "$tmp/hum.raw"
HOME=$paced_home timeout --foreground 60 "$cli" record --device paced --stop-silence 0 -o "$tmp/int/clip.glb" --csv "$tmp/int/clip.csv" \
  </dev/null >"$tmp/int.out" 2>"$tmp/int.err" &
pid=$!
# 3 s from the device's opening: the take (which starts a moment after it)
# holds at least one whole accent of the looped voice, wherever the loop
# stands, on a slow machine too (1.5 s could cut the voice to 0.7 s). The
# take can hold more than 3 s: what the feeder wrote into the FIFO before the
# take began (at most its 64 KiB, 0.74 s) is read at once.
wait_feeder_started
sleep 3
kill -INT $pid
wait $pid
rc=$?
stop_feeder
len=$(soxi -D "$tmp/int/clip.wav" 2>/dev/null || echo 0)
recorded=$(sed -n 's/^take 1: \([0-9.]*\) s recorded, ended at Ctrl-C.*/\1/p' "$tmp/int.out")
check "Ctrl-C ends the take and keeps it: exit 0, the take kept ($len s of ${recorded:-?} s recorded) and fitted" \
  '[ $rc -eq 0 ] && [ -s "$tmp/int/clip.glb" ] && [ -s "$tmp/int/clip.csv" ] && [ -n "$recorded" ] && awk -v l="$len" -v r="$recorded" "BEGIN { exit !(l > 0.8 && l <= r + 0.06 && r <= 3.8) }"'
check "Ctrl-C: no chatter on standard error" '[ ! -s "$tmp/int.err" ]'

# Two Ctrl-C in a take: it quits; the take's audio is kept and said so, not
# fitted, and no take was kept: exit 1.
mkdir -p "$tmp/int3"
start_feeder "$tmp/hum.raw"
HOME=$paced_home timeout --foreground 60 "$cli" record --device paced --stop-silence 0 -o "$tmp/int3/clip.glb" \
  </dev/null >"$tmp/int3.out" 2>"$tmp/int3.err" &
pid=$!
wait_feeder_started
sleep 1.5
kill -INT $pid
kill -INT $pid
wait $pid
rc=$?
stop_feeder
if grep -q "ended at a second Ctrl-C" "$tmp/int3.out"; then
  check "a second Ctrl-C quits: exit 1, only the take's audio kept, and said" \
    '[ $rc -eq 1 ] && [ "$(ls "$tmp/int3")" = clip.wav ] && grep -q "^take 1 is not fitted; its audio is kept in $tmp/int3/clip.wav$" "$tmp/int3.out" && grep -q "^no take kept$" "$tmp/int3.out"'
else
  # The two signals were one take apart (a slow machine): the second then
  # came while the take was fitted, which quits too.
  check "a second Ctrl-C quits: exit 0 or 1 as the take was kept or not" \
    '{ [ $rc -eq 1 ] && [ "$(ls "$tmp/int3")" = clip.wav ]; } || { [ $rc -eq 0 ] && [ -s "$tmp/int3/clip.glb" ]; }'
fi

# A Ctrl-C while a take is fitted (here a 3-minute take, read at once from
# the file device, whose analysis takes a while) quits at once: the take's
# audio kept, no clip and no temporary file; no take kept: exit 1.
mkdir -p "$tmp/int2"
for i in $(seq 1 80); do cat "$tmp/voice.raw"; done >"$tmp/long.raw"
mkdir -p "$tmp/home-long"
echo "pcm.long { type file; slave.pcm \"null\"; file \"/dev/null\"; infile \"$tmp/long.raw\"; format \"raw\"; }" >"$tmp/home-long/.asoundrc"
HOME=$tmp/home-long timeout --foreground 120 "$cli" record --device long --seconds 200 --stop-silence 0 \
  -o "$tmp/int2/clip.glb" </dev/null >"$tmp/int2.out" 2>"$tmp/int2.err" &
pid=$!
for i in $(seq 1 600); do [ -e "$tmp/int2/clip.wav" ] && break; sleep 0.01; done
kill -INT $pid
wait $pid
rc=$?
check "Ctrl-C while the take is fitted quits at once (exit 1: no take kept), the audio kept, nothing else written" \
  '[ $rc -eq 1 ] && [ -s "$tmp/int2/clip.wav" ] && [ "$(ls "$tmp/int2")" = clip.wav ]'
check "and says what it kept in one line" 'grep -q "^take 1 is not fitted; its audio is kept in $tmp/int2/clip.wav$" "$tmp/int2.out" && [ ! -s "$tmp/int2.err" ]'
[ $rc -eq 1 ] || { echo "    rc $rc"; sed 's/^/    /' "$tmp/int2.out" "$tmp/int2.err"; ls "$tmp/int2"; }

# --- in a real terminal of 80 x 24 (tmux) -------------------------------------
tm new-session -d -s keeper -x 80 -y 24 "sleep 3600"
pane() { tm capture-pane -p -J -t "$session" -S - 2>/dev/null; }
# Waits up to $2 s for text $1 to appear $3 times in the pane.
wait_for() {
  local i
  for i in $(seq 1 $(($2 * 10))); do
    [ "$(pane | grep -c -- "$1")" -ge "${3:-1}" ] && return 0
    sleep 0.1
  done
  return 1
}
# No line of the pane is as wide as the terminal (-J joins the lines a
# terminal wrapped, so a wrapped line is longer than it).
widest() { pane | awk '{ n = length($0); if (n > w) w = n } END { print w + 0 }'; }
sessions=0
start_session() { # COMMAND [COLUMNS]: a new session of COLUMNS (80) x 24 running it, its exit status in $tmp/done
  tm kill-session -t "$session" 2>/dev/null
  sessions=$((sessions + 1))
  session=take$sessions
  rm -f "$tmp/done"
  tm new-session -d -s "$session" -x "${2:-80}" -y 24 "$1; echo \"exit=\$?\" >'$tmp/done'; sleep 60"
}
wait_done() { local i; for i in $(seq 1 150); do [ -e "$tmp/done" ] && return 0; sleep 0.1; done; return 1; }

# 1. No voice: the meter is one line redrawn in place, it fits the
# terminal and follows its width; Ctrl-C ends the take (nothing to keep,
# nothing written), a second Ctrl-C quits with exit 1 (no take kept).
mkdir -p "$tmp/quiet-tty"
start_feeder "$tmp/silence.raw"
start_session "HOME='$paced_home' '$cli' record --device paced -o '$tmp/quiet-tty/clip.glb'"
wait_for "no voice yet" 15
sleep 2.5 # 5 s and more without voice
lines=$(pane | grep -c .)
meters=$(pane | grep -c "dBFS")
check "80x24, 5 s without voice: one meter line on the screen under the 3-line header ($meters meter lines, $lines lines)" \
  '[ "$meters" -eq 1 ] && [ "$lines" -eq 4 ]'
check "the meter says there is no voice yet, in full, and fits 80 columns (widest line $(widest))" \
  'pane | grep -q "no voice yet: speak louder, or closer" && [ "$(widest)" -lt 80 ]'
check "the meter's level is in dBFS, digital silence -120 as in the notes" 'pane | grep -q "^take 1 \[-*\] -120 dBFS "'
meter80=$(pane | grep "dBFS" | awk '{ print length($0) }')
# Wider: the meter stays as wide as at 80 columns, the lines after the take
# are wrapped at the new width (read when the terminal is resized).
tm resize-window -t "$session" -x 120 -y 24 2>/dev/null
sleep 1
meter120=$(pane | grep "dBFS" | tail -1 | awk '{ print length($0) }')
check "the meter fills the 80 columns and no more at 120 ($meter80 columns at 80, $meter120 at 120)" \
  '[ "$meter80" -eq 79 ] && [ "$meter120" -eq 79 ]'
tm send-keys -t "$session" C-c
wait_for "r or Enter: record take 1   q: quit" 10
check "Ctrl-C ends the take; no voice was heard, so nothing is kept, and it says so" \
  '[ $? -eq 0 ] && pane | grep -q "^take 1: .* recorded, ended at Ctrl-C; no voice heard (the loudest sound was -120 dBFS)" && [ -z "$(ls -A "$tmp/quiet-tty")" ]'
check "after the resize, that line is wrapped at 120 columns, not 80 (widest $(widest))" \
  '[ "$(widest)" -ge 80 ] && [ "$(widest)" -lt 120 ]'
tm send-keys -t "$session" C-c
wait_done
check "a second Ctrl-C quits: exit 1, no take kept" \
  'grep -q "exit=1" "$tmp/done" 2>/dev/null && pane | grep -q "^no take kept$"'
stop_feeder

# 1b. A terminal narrower than 80 columns: the meter and the lines fit it.
mkdir -p "$tmp/narrow-tty"
start_feeder "$tmp/silence.raw"
start_session "HOME='$paced_home' '$cli' record --device paced -o '$tmp/narrow-tty/clip.glb'" 50
wait_for "no voice yet" 15
check "50 columns: the meter fits with its short hint (widest line $(widest))" \
  'pane | grep -q "dBFS .* no voice yet$" && [ "$(widest)" -lt 50 ]'
tm send-keys -t "$session" C-c
wait_for "q: quit" 10
tm send-keys -t "$session" q
wait_done
check "50 columns: every line of the session fits (widest $(widest)); q quits, exit 1" \
  '[ "$(widest)" -lt 50 ] && grep -q "exit=1" "$tmp/done" 2>/dev/null'
stop_feeder

# 2. A take that starts in the middle of a voice, at a terminal.
mkdir -p "$tmp/mid-tty"
start_session "HOME='$file_home' '$cli' record --device mid -o '$tmp/mid-tty/clip.glb'"
wait_for "r or Enter: record take 2" 30
recorded=$(pane | sed -n 's/^take 1: \([0-9.]*\) s recorded, ended after 1 s of silence.*/\1/p')
check "80x24: the mid-voice take ends within 1.5 s of the silence after its 1.1 s of voice (${recorded:-?} s recorded)" \
  '[ -n "$recorded" ] && awk -v r="$recorded" "BEGIN { exit !(r <= 1.1 + 1.5) }"'
tm send-keys -t "$session" q
wait_done
check "q quits with a take kept: exit 0" 'grep -q "exit=0" "$tmp/done" 2>/dev/null && [ -s "$tmp/mid-tty/clip.glb" ]'

# 3. The whole loop: takes, the comparison, discard, Enter, Ctrl-C, quit.
mkdir -p "$tmp/tty"
echo "someone else's file" >"$tmp/tty/clip-2.glb"
start_feeder "$tmp/loop.raw"
# (In the takes' folder, as a user would: the names are short.)
start_session "cd '$tmp/tty' && HOME='$paced_home' '$cli' record --device paced -o clip.glb --csv clip.csv --html clip.html"
meter_seen=0
for i in $(seq 1 100); do
  if pane | grep -q "dBFS"; then meter_seen=1; break; fi
  sleep 0.05
done
check "the level meter shows while recording" '[ $meter_seen -eq 1 ]'
levels=$(for i in $(seq 1 10); do pane | grep -o "[-0-9]* dBFS" | tail -1; sleep 0.1; done | sort -u | wc -l)
check "the meter moves ($levels different levels in a second)" '[ "$levels" -ge 2 ]'
wait_for "r or Enter: record take 3   d: discard take 1   q: quit" 20
check "take 1 ends at the silence; the keys line offers the next take (3: clip-2 is taken), discard, quit" '[ $? -eq 0 ]'
check "take 1's files: clip.wav, clip.glb, clip.csv, clip.html, said in one line" \
  'pane | grep -q "^kept clip.wav, clip.glb, clip.csv, clip.html$" && [ -s "$tmp/tty/clip.html" ]'
tm send-keys -t "$session" r
wait_for "d: discard take 3" 20
check "r records take 3, compared with take 1 in a table" \
  '[ $? -eq 0 ] && pane | grep -q "R^2  segments   motion  accents (s of motion time)" && pane | grep -Eq "^take 1 +[-0-9.]+ +[0-9]+ +[0-9.]+ s  " && pane | grep -Eq "^take 3 +[-0-9.]+ +[0-9]+ +[0-9.]+ s  "'
check "the pages link: take 1's to take 3's and back" \
  'grep -q "\"next\":{\"page\":\"clip-3.html\",\"take\":3}" "$tmp/tty/clip.html" && grep -q "\"previous\":{\"page\":\"clip.html\",\"take\":1}" "$tmp/tty/clip-3.html"'
tm send-keys -t "$session" d
wait_for "discarded take 3" 10
check "d discards take 3: its files removed, and said so" \
  '[ $? -eq 0 ] && [ ! -e "$tmp/tty/clip-3.wav" ] && [ ! -e "$tmp/tty/clip-3.glb" ] && [ ! -e "$tmp/tty/clip-3.csv" ] && [ ! -e "$tmp/tty/clip-3.html" ] && pane | grep -q "^discarded take 3: removed clip-3.wav, clip-3.glb, clip-3.csv, clip-3.html$"'
check "take 1's page no longer links to it" 'grep -q "\"take\":1,\"previous\":null,\"next\":null" "$tmp/tty/clip.html"'
check "then the keys line: no discard" 'pane | grep . | tail -1 | grep -q "^r or Enter: record take 3   q: quit$"'
tm send-keys -t "$session" Enter
wait_for "d: discard take 3" 20 2
check "Enter records the next take (take 3 again)" '[ $? -eq 0 ] && [ -s "$tmp/tty/clip-3.glb" ]'
tm send-keys -t "$session" r
# Ctrl-C once the voice is on (the meter above -30 dBFS).
for i in $(seq 1 60); do
  pane | tail -1 | grep -Eq "^take 4 \[.*\] +-[12]?[0-9] dBFS" && break
  sleep 0.05
done
sleep 0.4
tm send-keys -t "$session" C-c
wait_for "d: discard take 4" 20
check "Ctrl-C ends take 4 and keeps it" \
  '[ $? -eq 0 ] && pane | grep -q "^take 4: .* recorded, ended at Ctrl-C; .* kept around the voice" && [ -s "$tmp/tty/clip-4.glb" ]'
tm send-keys -t "$session" q
wait_done
stop_feeder
check "q quits with takes kept (exit 0) and says which" \
  'grep -q "exit=0" "$tmp/done" 2>/dev/null && pane | grep -q "^kept 3 takes: clip.glb, clip-3.glb, clip-4.glb$"'
check "three takes kept, numbered around the existing clip-2.glb: clip, clip-3, clip-4" \
  '[ -s "$tmp/tty/clip.glb" ] && [ -s "$tmp/tty/clip-3.glb" ] && [ -s "$tmp/tty/clip-4.glb" ] && [ -s "$tmp/tty/clip.wav" ] && [ -s "$tmp/tty/clip-3.wav" ] && [ -s "$tmp/tty/clip-4.wav" ] && [ -s "$tmp/tty/clip-4.csv" ] && [ ! -e "$tmp/tty/clip-5.glb" ]'
check "none overwritten: clip-2.glb is still someone else's" \
  '[ "$(cat "$tmp/tty/clip-2.glb")" = "someone else'"'"'s file" ]'
check "the pages of the kept takes link in a chain: clip, clip-3, clip-4" \
  'grep -q "\"next\":{\"page\":\"clip-3.html\"" "$tmp/tty/clip.html" && grep -q "\"previous\":{\"page\":\"clip.html\",\"take\":1},\"next\":{\"page\":\"clip-4.html\",\"take\":4}" "$tmp/tty/clip-3.html" && grep -q "\"previous\":{\"page\":\"clip-3.html\",\"take\":3},\"next\":null" "$tmp/tty/clip-4.html"'
check "no line of the session wrapped at 80 columns (widest $(widest))" '[ "$(widest)" -lt 80 ]'
check "the terminal shows no library chatter" '! pane | grep -q -E "ALSA lib|jack|Jack|PortAudio"'
if [ $failed -gt 0 ]; then echo "--- the pane:"; pane | tail -40; fi
tm kill-session -t "$session" 2>/dev/null

echo "record: $passed passed, $failed failed"
[ $failed -eq 0 ]
