#!/usr/bin/env bash
# End to end from audio: a known chain of quintic segments (synth-voice chain)
# is voiced by synth-voice --f0-in with the pitch, in semitones above a baseline,
# proportional to the speed; `intomo fit` must recover the speed profile's shape
# (R² >= 0.97 after normalising both to unit area), and, when the CLI has
# `intomo segment --json`, its valleys must be the true via-points (±30 ms).
#
# usage: bash chain_audio_test.sh INTOMO_CLI SYNTH_VOICE BUILD_DIR
set -u
. "$(dirname "$0")/lib.sh"
test_begin chain_audio 3 3 "INTOMO_CLI SYNTH_VOICE BUILD_DIR" "$@"
cli=$1 synth=$2 build=$3
make_work "$build"

readonly PAD=0.15          # silence before and after the voice, seconds
readonly MIN_R2=0.97       # the issue's bar for the whole CLI from audio
readonly VIA_TOLERANCE=0.03

# seed:segments
cases="11:1 12:2 13:2 14:3 15:3 16:5"


# R² of the CSV's speed against the truth speed at the same motion time
# (audio_time_s - PAD), both normalised to unit area over the CSV's rows.
r_squared() { # truth.csv x.csv
  awk -F, -v pad="$PAD" '
    function truth_at(t,   lo, hi, mid, w) {
      if (t <= tt[0] || t >= tt[n - 1]) return 0  # at rest outside the motion
      lo = 0; hi = n - 1
      while (hi - lo > 1) { mid = int((lo + hi) / 2); if (tt[mid] <= t) lo = mid; else hi = mid }
      w = (t - tt[lo]) / (tt[hi] - tt[lo])
      return ts[lo] + w * (ts[hi] - ts[lo])
    }
    BEGIN { n = 0; m = 0 }
    FILENAME == ARGV[1] { if (FNR > 1) { tt[n] = $1 + 0; ts[n] = $2 + 0; n++ } next }
    FNR == 1 {
      for (i = 1; i <= NF; i++) col[$i] = i
      if (!("time_s" in col) || !("audio_time_s" in col) || !("speed" in col)) {
        print "error: the CSV lacks time_s, audio_time_s or speed"; bad = 1; exit
      }
      next
    }
    {
      t[m] = $col["time_s"] + 0
      a[m] = $col["speed"] + 0
      b[m] = truth_at($col["audio_time_s"] - pad)
      m++
    }
    END {
      if (bad) exit 1
      if (n < 2 || m < 3) { print "error: too few rows"; exit 1 }
      for (i = 1; i < m; i++) {
        dt = t[i] - t[i - 1]
        area_a += 0.5 * dt * (a[i] + a[i - 1])
        area_b += 0.5 * dt * (b[i] + b[i - 1])
      }
      if (!(area_a > 0) || !(area_b > 0)) { print "error: zero area"; exit 1 }
      for (i = 0; i < m; i++) { a[i] /= area_a; b[i] /= area_b; mean += b[i] / m }
      for (i = 0; i < m; i++) { res += (a[i] - b[i]) ^ 2; tot += (b[i] - mean) ^ 2 }
      printf "%.4f\n", 1 - res / tot
    }' "$1" "$2"
}

for c in $cases; do
  seed=${c%%:*}
  segments=${c##*:}
  dir="$work/seed$seed-m$segments"
  mkdir -p "$dir"
  why=""
  r2="-"
  via_note=""
  if ! "$synth" chain --seed "$seed" --segments "$segments" --out-dir "$dir" 2>"$dir/err"; then
    why="synth-voice chain failed: $(head -n 1 "$dir/err")"
  elif ! "$synth" -o "$dir/voice.wav" --f0-in "$dir/f0.csv" --rate 22050 --vowel u \
      --pad "$PAD" 2>"$dir/err"; then
    why="synth-voice failed: $(head -n 1 "$dir/err")"
  elif ! "$cli" fit "$dir/voice.wav" -o "$dir/x.glb" --csv "$dir/x.csv" -q 2>"$dir/err"; then
    why="intomo fit failed: $(head -n 1 "$dir/err")"
  elif ! r2=$(r_squared "$dir/truth.csv" "$dir/x.csv"); then
    why="cannot compare: $r2"
    r2="-"
  elif ! awk -v r="$r2" -v bar="$MIN_R2" 'BEGIN { exit !(r >= bar) }'; then
    why="R² $r2 < $MIN_R2"
  fi

  # Best effort: the valleys `intomo segment --json` finds are the true via-points.
  if [ -f "$dir/voice.wav" ] && "$cli" segment "$dir/voice.wav" --json >"$dir/segment.json" 2>/dev/null; then
    flat=$(tr -d '\n\r' <"$dir/segment.json")
    case $flat in
      *'"valleys"'*)
        found=$(printf '%s' "$flat" |
          sed -n 's/.*"valleys"[[:space:]]*:[[:space:]]*\[\([^]]*\)\].*/\1/p' |
          grep -o '"time_s"[[:space:]]*:[[:space:]]*[-+0-9.eE]*' | sed 's/.*://')
        via_note=$(printf '%s\n' "$found" | awk -v pad="$PAD" -v tol="$VIA_TOLERANCE" \
            -v want="$((segments - 1))" '
          BEGIN { n = 0; m = 0 }
          FILENAME == ARGV[1] { if ($1 != "") truth[n++] = $1 + 0; next }
          $1 != "" { got[m++] = $1 - pad }
          END {
            if (m != want || n != want) { printf "valleys %d, want %d", m, want; exit 1 }
            for (i = 0; i < m; i++) {
              e = got[i] - truth[i]; if (e < 0) e = -e
              if (e > worst) worst = e
            }
            if (m == 0) { printf "valleys 0"; exit 0 }
            printf "valleys %d, worst via error %.3f s", m, worst
            exit !(worst <= tol)
          }' "$dir/via.csv" -) || why="${why:+$why; }segment: $via_note (tolerance $VIA_TOLERANCE s)"
        ;;
      *) via_note="segment --json has no \"valleys\"" ;;
    esac
  fi

  if [ -z "$why" ]; then
    ok "seed $seed segments $segments R² $r2${via_note:+ ($via_note)}"
  else
    case $why in *segment:*) via_note="" ;; esac
    bad "seed $seed segments $segments R² $r2: $why${via_note:+ ($via_note)}"
  fi
done

summary
