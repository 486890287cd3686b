#!/usr/bin/env bash
# The bad-input suite (issue 7): each case exits 1 with one line on
# standard error naming the input and the reason, and leaves no output file.
# usage: bad_input_test.sh INTOMO MAKE_BAD_INPUTS SOURCE_DIR BUILD_DIR
set -u
REFUSAL_TIMEOUT_S=120
. "$(dirname "$0")/refusal.sh"
refusal_setup bad_input "$1" "$4" "$2"
wav=$3/samples/two-accents.wav

# refuses DESCRIPTION PATTERN NAMED -- ARGS... (tests/refusal.sh): exit 1,
# exactly one stderr line "intomo: ..." containing NAMED and matching
# PATTERN, nothing in $work/out.
fit_refuses() { # DESCRIPTION PATTERN FILE
  refuses "$1" "$2" "$3" -- fit "$3" -o "$work/out/clip.glb" --csv "$work/out/clip.csv" \
    --report "$work/out/fit.json" --plot "$work/out/fit.svg"
}

# Files.
fit_refuses "missing file" "cannot open" "$work/in/missing.wav"
fit_refuses "directory" "directory" "$work/in"
: > "$work/in/empty.wav"
fit_refuses "empty file" "empty" "$work/in/empty.wav"
printf 'hello, this is text\n' > "$work/in/text.wav"
fit_refuses "text named .wav" "not a sound file" "$work/in/text.wav"
fit_refuses "PNG named .wav" "not a sound file" "$work/in/png.wav"
fit_refuses "truncated WAV header" "not a sound file" "$work/in/truncated-header.wav"
fit_refuses "data chunk longer than the file" "no voiced sound|lasts only" "$work/in/long-data-chunk.wav"
fit_refuses "zero frames" "no samples|not a sound file" "$work/in/zero-frames.wav"
# (No voiced sound: "intomo: FILE: no voiced sound found ...; hum or say a vowel ...")
fit_refuses "5 ms clip" "^intomo: $work/in/5ms.wav: no voiced sound found: the audio lasts only 5 ms; hum or say a vowel" "$work/in/5ms.wav"
fit_refuses "silence" "^intomo: $work/in/silence.wav: no voiced sound found .*; hum or say a vowel" "$work/in/silence.wav"
fit_refuses "white noise" "^intomo: $work/in/white-noise.wav: no voiced sound found .*; hum or say a vowel" "$work/in/white-noise.wav"
fit_refuses "square wave" "does not rise or fall" "$work/in/square.wav"
fit_refuses "NaN sample" "NaN or infinite" "$work/in/nan.wav"
fit_refuses "infinite sample" "NaN or infinite" "$work/in/inf.wav"
fit_refuses "1 Hz sample rate" "sample rate 1 Hz" "$work/in/rate-1hz.wav"
fit_refuses "1 MHz sample rate" "sample rate 1000000 Hz" "$work/in/rate-1mhz.wav"
fit_refuses "eleven minutes" "longer than the 600 s limit" "$work/in/eleven-minutes.wav"
refuses "text on standard input" "not a sound file" "standard input" -- \
  fit - -o "$work/out/clip.glb" < "$work/in/text.wav"
# 64 channels is valid input: averaged to mono, it fits.
if "$cli" fit "$work/in/64-channels.wav" -o "$work/out/64.glb" -q && [ -s "$work/out/64.glb" ]; then ok
else bad "64 channels of a hum did not fit"; fi

# Options.
o=(fit "$wav" -o "$work/out/clip.glb" --csv "$work/out/clip.csv")
refuses "non-numeric target" "three numbers" "--target" -- "${o[@]}" --target a,b,c
refuses "NaN start" "three numbers" "--start" -- "${o[@]}" --start nan,0,0
refuses "infinite start velocity" "three numbers" "--start-velocity" -- "${o[@]}" --start-velocity inf,0,0
refuses "target equal to the start" "target is the start" "$wav" -- "${o[@]}" --start 0,1,0 --target 0,1,0 --rig none
refuses "target 1 km away" "beyond 100 m" "$wav" -- "${o[@]}" --target 1000,0,0 --rig none
refuses "zero duration" "greater than 0" "--duration" -- "${o[@]}" --duration 0
refuses "negative duration" "greater than 0" "--duration" -- "${o[@]}" --duration -2
refuses "--segments 0" "whole number" "--segments" -- "${o[@]}" --segments 0
refuses "--fps 0" "between 1 and 1000" "--fps" -- "${o[@]}" --fps 0
refuses "--fps 100000" "between 1 and 1000" "--fps" -- "${o[@]}" --fps 100000
refuses "output in a missing directory" "cannot write" "$work/out/no/such/clip.glb" -- \
  fit "$wav" -o "$work/out/no/such/clip.glb"
cp "$wav" "$work/in/take.wav"
refuses "output equal to the input" "overwrite the input" "$work/in/take.wav" -- \
  fit "$work/in/take.wav" -o "$work/out/clip.glb" --csv "$work/in/take.wav"
cmp -s "$wav" "$work/in/take.wav" && ok || bad "the input was changed"
refuses "unwritable output" "cannot write" "/proc/intomo-clip.glb" -- \
  fit "$wav" -o /proc/intomo-clip.glb

# A failed run keeps what was there: an existing clip is not touched.
"$cli" fit "$wav" -o "$work/in/keep.glb" -q
cp "$work/in/keep.glb" "$work/in/keep.before"
"$cli" fit "$work/in/nan.wav" -o "$work/in/keep.glb" 2>/dev/null
cmp -s "$work/in/keep.glb" "$work/in/keep.before" && ok || bad "a failed run changed an existing clip"
ls -a "$work/in" | grep -q '\.intomo-' && bad "temporary files left behind" || ok

summary
