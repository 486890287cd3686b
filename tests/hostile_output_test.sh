#!/usr/bin/env bash
# Odd outputs and inputs (issue 25) through the CLI: '-' and /dev/stdout for
# the text outputs (standard output, the summary moving to standard error),
# devices, FIFOs, sockets and block devices as outputs (written through or
# refused, never replaced), a run that fails after some output could be
# renamed (another user's file in a sticky folder, an immutable file, a
# stream that fails: every file as it was, nothing left), output names of
# every legal length, links; standard input and streams of any length
# (bounded by --max-duration in bytes), and names that would drive the
# terminal. Every case runs as the user running the test and, when that is
# root, again as nobody (setpriv). Time and memory: bench/hostile/run.sh.
# usage: hostile_output_test.sh INTOMO SOURCE_DIR BUILD_DIR
set -u
# The system's programs (as ctest runs the tests), which nobody can run too.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
src=$(cd "$2" && pwd)
. "$(dirname "$0")/refusal.sh"
work_cleanup() {
  chattr -i "$work"/*/immutable.csv 2>/dev/null
  [ -n "${reader:-}" ] && kill "$reader" 2>/dev/null
}
refusal_setup hostile_output "$1" "$3"
cp "$src/samples/one-accent.wav" "$work/voice.wav"
wav=$work/voice.wav

# A folder anyone may write in and only owners may replace in, with root's
# file in it (another user's, for nobody).
mkdir -m 1777 "$work/sticky"
echo "root's" > "$work/sticky/theirs.csv"
chmod 666 "$work/sticky/theirs.csv"

# run USER ARGS..., as USER COMMAND... and refused WHAT PATTERN (the last
# run, $rc and $work/stderr, is a one-line refusal matching PATTERN): tests/refusal.sh.
# no_temporaries WHAT DIR...: no hidden .intomo- file left.
no_temporaries() {
  local what=$1
  shift
  if ls -a "$@" 2>/dev/null | grep -q '\.intomo-'; then bad "$what: hidden files left: $(ls -a "$@" | grep '\.intomo-')"
  else ok; fi
}

for user in "${users[@]}"; do
  out=$work/out-$user
  mkdir -p "$out"
  [ "$user" = nobody ] && chown nobody:nogroup "$out"
  cd "$out" || exit 1

  # '-' is standard output for --report, --csv, --plot and --html, the summary
  # then on standard error; no file named '-'.
  for option in --report --csv --plot --html; do
    run "$user" fit "$wav" -o "$out/clip.glb" "$option" - > "$work/stdout" 2> "$work/stderr"
    rc=$?
    case $option in
      --report) head='{' ;; --csv) head='time_s,audio_time_s' ;; --plot) head='<?xml' ;; --html) head='<!DOCTYPE' ;;
    esac
    if [ $rc -eq 0 ] && head -c 20 "$work/stdout" | grep -qF -- "$head" && [ ! -e "$out/-" ] &&
      grep -q "wrote $out/clip.glb, standard output" "$work/stderr"; then ok
    else bad "$user: $option -: exit $rc, stdout $(head -c 40 "$work/stdout"), stderr $(head -c 200 "$work/stderr"), $(ls "$out")"; fi
  done
  # /dev/stdout when standard output is a file and a pipe: the same; the link stays.
  before=$(ls -l /dev/stdout)
  run "$user" fit "$wav" -o "$out/clip.glb" --csv /dev/stdout > "$work/stdout" 2> "$work/stderr"
  rc=$?
  if [ $rc -eq 0 ] && head -1 "$work/stdout" | grep -q '^time_s,' && [ "$(ls -l /dev/stdout)" = "$before" ]; then ok
  else bad "$user: --csv /dev/stdout to a file: exit $rc, $(head -c 100 "$work/stdout")"; fi
  lines=$(run "$user" fit "$wav" -o "$out/clip.glb" --report /dev/stdout 2> "$work/stderr" | grep -c '"intomo_version"')
  [ "$lines" = 1 ] && [ -L /dev/stdout ] && ok || bad "$user: --report /dev/stdout to a pipe: $lines reports"
  # The clip over the character it is made from: refused, the character kept.
  cp "$src/tests/data/characters/RiggedFigure.glb" "$out/hero.glb"
  chmod 644 "$out/hero.glb"
  run "$user" fit "$wav" --character "$out/hero.glb" -o "$out/hero.glb" -q 2> "$work/stderr"
  rc=$?
  refused "$user: -o the character itself" "hero.glb: the output would overwrite the character" &&
    { cmp -s "$out/hero.glb" "$src/tests/data/characters/RiggedFigure.glb" && ok ||
      bad "$user: the character was overwritten"; }
  rm -f "$out/hero.glb"
  # Two outputs to standard output: refused before any work.
  run "$user" fit "$wav" -o "$out/clip2.glb" --csv - --report /dev/stdout > /dev/null 2> "$work/stderr"
  rc=$?
  refused "$user: --csv - and --report /dev/stdout" "a second output to standard output" &&
    { [ ! -e "$out/clip2.glb" ] && ok || bad "$user: two outputs to standard output: the clip was written"; }

  # Devices: written through, never replaced.
  run "$user" fit "$wav" -o "$out/clip.glb" --csv /dev/null --report /dev/null -q 2> "$work/stderr"
  rc=$?
  refused "$user: --csv and --report both /dev/null" "named by both"
  run "$user" fit "$wav" -o "$out/clip.glb" --csv /dev/null -q 2> "$work/stderr"
  rc=$?
  if [ $rc -eq 0 ] && [ -c /dev/null ] && [ "$(stat -c %a /dev/null)" = 666 ]; then ok
  else bad "$user: --csv /dev/null: exit $rc, /dev/null is now $(ls -l /dev/null)"; fi
  # A FIFO with a reader gets the CSV and stays a FIFO; one with none is
  # refused (not waited for) and nothing is written.
  as "$user" mkfifo "$out/fifo.csv"
  timeout 60 cat "$out/fifo.csv" > "$work/from-fifo.csv" &
  reader=$!
  # Opening it for writing here returns once the reader has it open, so
  # intomo finds a reader however late the machine lets cat start; the
  # reader ends when both have closed it.
  exec 3> "$out/fifo.csv"
  run "$user" fit "$wav" -o "$out/clip.glb" --csv "$out/fifo.csv" -q 2> "$work/stderr"
  rc=$?
  exec 3>&-
  wait "$reader"
  reader=
  if [ $rc -eq 0 ] && [ -p "$out/fifo.csv" ] && head -1 "$work/from-fifo.csv" | grep -q '^time_s,'; then ok
  else bad "$user: --csv FIFO with a reader: exit $rc, $(ls -l "$out/fifo.csv"), $(head -c 60 "$work/from-fifo.csv")"; fi
  rm -f "$out/clip.glb"
  run "$user" fit "$wav" -o "$out/clip.glb" --csv "$out/fifo.csv" -q 2> "$work/stderr"
  rc=$?
  refused "$user: --csv FIFO that no program reads" "fifo.csv: cannot write: a FIFO that no program is reading" &&
    { [ ! -e "$out/clip.glb" ] && [ -p "$out/fifo.csv" ] && ok || bad "$user: a FIFO with no reader: the clip was written or the FIFO replaced"; }
  rm -f "$out/fifo.csv"
  # A socket and a block device: refused before any work.
  as "$user" python3 -c 'import socket, sys; socket.socket(socket.AF_UNIX).bind(sys.argv[1])' "$out/socket.csv"
  run "$user" fit "$wav" -o "$out/clip.glb" --csv "$out/socket.csv" -q 2> "$work/stderr"
  rc=$?
  refused "$user: --csv a socket" "socket.csv: is a socket" &&
    { [ -S "$out/socket.csv" ] && [ ! -e "$out/clip.glb" ] && ok || bad "$user: a socket output: replaced, or the clip written"; }
  rm -f "$out/socket.csv"
  if [ "$(id -u)" -eq 0 ] && mknod "$work/block-$user" b 7 255 2>/dev/null; then
    run "$user" fit "$wav" -o "$out/clip.glb" --report "$work/block-$user" -q 2> "$work/stderr"
    rc=$?
    refused "$user: --report a block device" "is a block device" &&
      { [ -b "$work/block-$user" ] && ok || bad "$user: the block device was replaced"; }
    rm -f "$work/block-$user"
  fi
  # A folder, a missing folder, a link to nothing: refused before any work.
  run "$user" fit "$wav" -o "$out/clip.glb" --csv "$out" -q 2> "$work/stderr"
  rc=$?
  refused "$user: --csv a folder" "is a directory"
  run "$user" fit "$wav" -o "$out/no/such/clip.glb" -q 2> "$work/stderr"
  rc=$?
  refused "$user: -o in a missing folder" "cannot write: No such file or directory"
  as "$user" ln -s "$out/nothing-there.csv" "$out/dangling.csv"
  run "$user" fit "$wav" -o "$out/clip.glb" --csv "$out/dangling.csv" -q 2> "$work/stderr"
  rc=$?
  refused "$user: --csv a link to nothing" "a symbolic link to nothing"
  rm -f "$out/dangling.csv" "$out/clip.glb"
  # Through a link to a file: the file it leads to is replaced, the link stays.
  as "$user" sh -c "echo old > '$out/real.csv' && ln -s real.csv '$out/link.csv'"
  run "$user" fit "$wav" -o "$out/clip.glb" --csv "$out/link.csv" -q 2> "$work/stderr"
  rc=$?
  if [ $rc -eq 0 ] && [ -L "$out/link.csv" ] && head -1 "$out/real.csv" | grep -q '^time_s,'; then ok
  else bad "$user: --csv through a link: exit $rc, $(ls -l "$out/link.csv" "$out/real.csv")"; fi
  rm -f "$out/link.csv" "$out/real.csv"

  # A failed run leaves every target as it was. The clip exists before (at
  # another key rate, so that the clip a failed run makes differs from it).
  run "$user" fit "$wav" -o "$out/keep.glb" --fps 24 -q
  cp "$out/keep.glb" "$work/keep-$user.glb"
  if [ "$user" != root ]; then
    # Another user's file in a sticky folder: refused before the clip is
    # renamed ("cannot write: Operation not permitted" came after it).
    run "$user" fit "$wav" -o "$out/keep.glb" --csv "$work/sticky/theirs.csv" -q 2> "$work/stderr"
    rc=$?
    refused "$user: --csv another user's file in a sticky folder" "theirs.csv: cannot write: another user's file in a sticky folder"
    cmp -s "$out/keep.glb" "$work/keep-$user.glb" && grep -q "root's" "$work/sticky/theirs.csv" && ok ||
      bad "$user: the sticky-folder refusal changed the clip or the file"
    # A new clip in a folder it cannot write.
    run "$user" fit "$wav" -o "$work/sticky/../clip.glb" -q 2> "$work/stderr"
    rc=$?
    refused "$user: -o in a folder it cannot write" "cannot write"
  fi
  # A rename that fails after the clip's (an immutable file, when the file
  # system has the flag): the clip put back.
  if [ "$(id -u)" -eq 0 ] && echo old > "$out/immutable.csv" && chattr +i "$out/immutable.csv" 2>/dev/null; then
    run "$user" fit "$wav" -o "$out/keep.glb" --csv "$out/immutable.csv" -q 2> "$work/stderr"
    rc=$?
    refused "$user: --csv an immutable file" "immutable.csv: cannot write"
    cmp -s "$out/keep.glb" "$work/keep-$user.glb" && ok ||
      bad "$user: the clip was changed by a run whose CSV could not be renamed"
    chattr -i "$out/immutable.csv"
    rm -f "$out/immutable.csv"
  fi
  # A stream that fails after the files are in place: the files put back,
  # a new one removed.
  run "$user" fit "$wav" -o "$out/keep.glb" --report "$out/new.json" --csv /dev/full -q 2> "$work/stderr"
  rc=$?
  refused "$user: --csv /dev/full" "/dev/full: cannot write: No space left on device"
  cmp -s "$out/keep.glb" "$work/keep-$user.glb" && [ ! -e "$out/new.json" ] && ok ||
    bad "$user: a failed stream left the clip changed or the report written"
  # A reader that goes away (after 1 byte of a 2 MB page, more than a pipe
  # holds): a one-line error, not a silent SIGPIPE.
  run "$user" fit "$wav" -o "$out/keep.glb" --html - -q 2> "$work/stderr" | head -c 1 > /dev/null
  rc=${PIPESTATUS[0]}
  refused "$user: --html - into a pipe closed early" "standard output: cannot write: Broken pipe"
  cmp -s "$out/keep.glb" "$work/keep-$user.glb" && ok || bad "$user: a broken pipe left the clip changed"
  no_temporaries "$user: the failed runs" "$out" "$work/sticky"

  # Output names of every legal length: the hidden name beside a 255-byte
  # name is no longer than the limit ("File name too long" before).
  for length in 250 255; do
    name=$(printf 'n%.0s' $(seq 1 $((length - 4))))
    run "$user" fit "$wav" -o "$out/$name.glb" --csv "$out/${name}.csv" -q 2> "$work/stderr"
    rc=$?
    [ $rc -eq 0 ] && [ -s "$out/$name.glb" ] && [ -s "$out/$name.csv" ] && ok ||
      bad "$user: $length-byte output names: exit $rc: $(cat "$work/stderr")"
    rm -f "$out/$name.glb" "$out/$name.csv"
  done
  name=$(printf 'n%.0s' $(seq 1 252))
  run "$user" fit "$wav" -o "$out/$name.glb" -q 2> "$work/stderr"
  rc=$?
  refused "$user: a 256-byte output name" "File name too long"
  no_temporaries "$user: the long names" "$out"

  # A name that would drive the terminal: escaped.
  evil="$out/evil$(printf '\033[31m\342\200\256\001')x"
  run "$user" fit "$wav" -o "$evil.obj" -q 2> "$work/stderr"
  rc=$?
  refused "$user: an output named with ESC, RLO and ^A" 'evil\\x1B\[31m\\u\{202E\}\\x01x\.obj'

  # Standard input and streams: bounded by --max-duration in bytes.
  run "$user" fit - -o "$out/clip.glb" -q < /dev/zero 2> "$work/stderr"
  rc=$?
  refused "$user: /dev/zero on standard input" "standard input: not a sound file libsndfile can read \(no sound file header in its first 1024 KiB\)"
  head -c 100000000 /dev/urandom | run "$user" fit - -o "$out/clip.glb" -q 2> "$work/stderr"
  rc=${PIPESTATUS[1]}
  refused "$user: random bytes on standard input" "no sound file header"
  # A 20 s voice on standard input: refused with --max-duration 5, as a
  # WAV whose header says so and as one streamed with no length in it.
  sox -n -r 16000 -b 16 -c 1 "$work/long.wav" synth 20 sine 150-300 vol 0.3 2>/dev/null
  run "$user" fit - -o "$out/clip.glb" -q --max-duration 5 < "$work/long.wav" 2> "$work/stderr"
  rc=$?
  refused "$user: 20 s on standard input, --max-duration 5" "standard input: .*longer than the 5 s limit"
  sox "$work/long.wav" -t wav - 2>/dev/null | run "$user" fit - -o "$out/clip.glb" -q --max-duration 5 2> "$work/stderr"
  rc=${PIPESTATUS[1]}
  refused "$user: 20 s streamed, --max-duration 5" "standard input: .*(longer than the 5 s limit|more bytes than 5 s)"
  # Two minutes streamed with --max-duration 5: refused once more bytes came
  # than 5 s of 16-bit mono at 16 kHz take, not read to the end.
  sox -n -r 16000 -b 16 -c 1 -t wav - synth 120 sine 150-300 vol 0.3 2>/dev/null |
    run "$user" fit - -o "$out/clip.glb" -q --max-duration 5 2> "$work/stderr"
  rc=${PIPESTATUS[1]}
  refused "$user: 120 s streamed, --max-duration 5" "standard input: more bytes than 5 s of its audio can take"
  for format in flac ogg; do
    sox "$wav" -t "$format" - 2>/dev/null | run "$user" fit - -o "$out/clip.glb" -q 2> "$work/stderr"
    rc=${PIPESTATUS[1]}
    [ "$rc" -eq 0 ] && [ -s "$out/clip.glb" ] && ok || bad "$user: $format on standard input: exit $rc: $(cat "$work/stderr")"
  done
  run "$user" fit "$wav" -o "$out/clip.glb" --max-duration 3601 -q 2> "$work/stderr"
  rc=$?
  refused "$user: --max-duration 3601" "--max-duration 3601: must be more than 0 and at most 3600"
  # A FIFO as the input is a stream too.
  as "$user" mkfifo "$out/voice.fifo"
  timeout 60 cp "$wav" "$out/voice.fifo" &
  run "$user" fit "$out/voice.fifo" -o "$out/clip.glb" -q 2> "$work/stderr"
  rc=$?
  wait
  [ $rc -eq 0 ] && [ -s "$out/clip.glb" ] && ok || bad "$user: a FIFO as the input: exit $rc: $(cat "$work/stderr")"
  rm -f "$out/voice.fifo"
  # contour: '-o -' is standard output; '--plot -' beside the CSV there is refused.
  run "$user" contour "$wav" -o - > "$work/stdout" 2> "$work/stderr"
  rc=$?
  [ $rc -eq 0 ] && head -1 "$work/stdout" | grep -q '^time_s,f0_hz' && [ ! -e "$out/-" ] && ok ||
    bad "$user: contour -o -: exit $rc"
  run "$user" contour "$wav" --plot - > /dev/null 2> "$work/stderr"
  rc=$?
  refused "$user: contour --plot - with the CSV on standard output" "standard output has the contour CSV"
  cd "$work" || exit 1
done

summary
