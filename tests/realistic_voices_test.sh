#!/usr/bin/env bash
# The fit on realistic voices: a few cheap self-checks of synth-voice fujisaki,
# then bench/realistic/run.sh over its 24 voices; fails when a self-check or one of
# the bench's targets fails (worst R² >= 0.93, mean R² >= 0.96, one segment
# per accent on every voice, jerk <= 0.5 x the 100 ms chain's on every voice).
#
# usage: bash realistic_voices_test.sh INTOMO SYNTH_VOICE BUILD_DIR
set -u
. "$(dirname "$0")/lib.sh"
test_begin realistic_voices 3 3 "INTOMO SYNTH_VOICE BUILD_DIR" "$@"
cli=$1 synth=$2 build=$3
bench="$(cd "$(dirname "$0")" && pwd)/../bench/realistic/run.sh"
make_work "$build"
check() { # ok|fail TEXT
  if [ "$1" = ok ]; then ok "$2"; else bad "$2"; fi
}

# --- synth-voice fujisaki self-checks -------------------------------------

# The same arguments give the same bytes; another seed gives other bytes.
same=ok
for run in a b; do
  "$synth" fujisaki -o "$work/same-$run.wav" --group spoken --seed 3 --truth "$work/same-$run.csv" \
    --accents "$work/same-$run.acc" >"$work/same-$run.txt" 2>&1 || same=fail
done
"$synth" fujisaki -o "$work/other.wav" --group spoken --seed 4 -q 2>/dev/null || same=fail
cmp -s "$work/same-a.wav" "$work/same-b.wav" && cmp -s "$work/same-a.csv" "$work/same-b.csv" &&
  cmp -s "$work/same-a.acc" "$work/same-b.acc" || same=fail
cmp -s "$work/same-a.wav" "$work/other.wav" && same=fail
check "$same" "synth-voice fujisaki: the same seed gives the same bytes, another seed other bytes"

# Per group: the voiced truth frames are where the audio has energy, and the
# accents printed = peaks (>= 2 st, >= 0.2 s apart) of the voiced truth =
# rows of accents.csv.
selfcheck_py='
import csv, math, re, sys, wave, array
wav, truth, accents, summary = sys.argv[1:5]
w = wave.open(wav)
rate, n = w.getframerate(), w.getnframes()
x = array.array("h", w.readframes(n))
rows = list(csv.DictReader(open(truth)))
t = [float(r["time_s"]) for r in rows]
f0 = [float(r["f0_hz"]) for r in rows]
vo = [r["voiced"] == "1" for r in rows]
half = int(0.01 * rate)
def rms(tc):
    c = int(round(tc * rate)); a, b = max(0, c - half), min(n, c + half)
    return math.sqrt(sum(v * v for v in x[a:b]) / max(1, b - a)) + 1e-9
level = [20 * math.log10(rms(tc)) for tc in t]
quiet = sorted(l for l, v in zip(level, vo) if not v)
floor = quiet[len(quiet) // 5] if quiet else min(level)
thr = floor + 10.0
nv = sum(vo)
loud_voiced = sum(1 for l, v in zip(level, vo) if v and l > thr) / max(1, nv)
low = [v for l, v in zip(level, vo) if l <= thr]
silent_unvoiced = (len(low) - sum(low)) / max(1, len(low))
lowf = min(f for f, v in zip(f0, vo) if v)
tv = [a for a, v in zip(t, vo) if v]
p = [12 * math.log2(f / lowf) for f, v in zip(f0, vo) if v]
peaks = []
i = 1
while i < len(p) - 1:
    if p[i] > p[i - 1]:
        j = i
        while j + 1 < len(p) and p[j + 1] == p[i]: j += 1
        if j + 1 < len(p) and p[j + 1] < p[i]:
            k = (i + j) // 2
            l = r = p[k]; m = i - 1
            while m >= 0 and p[m] <= p[k]: l = min(l, p[m]); m -= 1
            m = j + 1
            while m < len(p) and p[m] <= p[k]: r = min(r, p[m]); m += 1
            if p[k] - max(l, r) >= 2.0: peaks.append(tv[k])
        i = j
    i += 1
apart = all(b - a >= 0.2 for a, b in zip(peaks, peaks[1:]))
printed = int(re.search(r"(\d+) accents", open(summary).read()).group(1))
listed = len(list(csv.DictReader(open(accents))))
ok = loud_voiced >= 0.95 and silent_unvoiced >= 0.95 and printed == len(peaks) == listed and apart and printed >= 1
print("%s voiced frames with energy %.3f, quiet frames unvoiced %.3f, accents printed %d, truth peaks %d, accents.csv %d%s"
      % ("ok" if ok else "fail", loud_voiced, silent_unvoiced, printed, len(peaks), listed, "" if apart else ", peaks closer than 0.2 s"))
'
for v in sung2 hummed5 spoken1 spoken5 acted4; do
  group=${v%%[0-9]*}
  seed=${v#"$group"}
  d="$work/self-$v"
  mkdir -p "$d"
  if ! "$synth" fujisaki -o "$d/voice.wav" --group "$group" --seed "$seed" --truth "$d/truth.csv" \
      --accents "$d/accents.csv" >"$d/summary.txt" 2>"$d/err"; then
    check fail "synth-voice fujisaki $v: $(head -n 1 "$d/err")"
    continue
  fi
  line=$(python3 -c "$selfcheck_py" "$d/voice.wav" "$d/truth.csv" "$d/accents.csv" "$d/summary.txt" 2>&1 | tail -n 1)
  check "${line%% *}" "synth-voice fujisaki $v: ${line#* }"
done

# An explicit voice: one accent, no phrase command, so the plateau is
# Fb * exp(Aa * gamma) exactly, and the voice is 0 before its onset.
d="$work/explicit"
mkdir -p "$d"
if "$synth" fujisaki -o "$d/voice.wav" --base-hz 110 --accent 0.4:1.0:0.4 --voice 0.2:1.3 \
    --truth "$d/truth.csv" --accents "$d/accents.csv" --jitter 0 --shimmer 0 >"$d/summary.txt" 2>"$d/err" &&
  awk -F, 'NR > 1 && $1 == "0.90" { plateau = $2 } NR > 1 && $1 == "0.10" { before = $2 + $3 }
    END { want = 110 * exp(0.4 * 0.9); e = plateau / want - 1; if (e < 0) e = -e
          exit !(e < 1e-3 && before == 0) }' "$d/truth.csv" &&
  grep -q ' 1 accents' "$d/summary.txt"; then
  check ok "synth-voice fujisaki explicit: the plateau is Fb*exp(Aa*gamma), one accent"
else
  check fail "synth-voice fujisaki explicit: $(head -n 1 "$d/err" "$d/summary.txt" 2>/dev/null | tr '\n' ' ')"
fi

# A bad argument: exit 1, one line on standard error.
"$synth" fujisaki -o "$work/bad.wav" --group whispered >"$work/bad.out" 2>"$work/bad.err"
rc=$?
if [ "$rc" -eq 1 ] && [ "$(wc -l <"$work/bad.err")" -eq 1 ] && [ ! -e "$work/bad.wav" ]; then
  check ok "synth-voice fujisaki --group whispered: refused ($(cat "$work/bad.err"))"
else
  check fail "synth-voice fujisaki --group whispered: exit $rc, $(wc -l <"$work/bad.err") lines on stderr"
fi

# --- the bench: all 24 voices (about 25 s on 2 shared cores) -----------------
bash "$bench" "$cli" "$synth" "$work/bench" >"$work/bench.md" 2>"$work/bench.err"
rc=$?
cat "$work/bench.md"
[ -s "$work/bench.err" ] && sed 's/^/bench: /' "$work/bench.err"
if [ "$rc" -ge 2 ]; then
  check fail "bench/realistic/run.sh failed to run (exit $rc)"
else
  while IFS= read -r line; do
    case $line in
      "PASS "*) check ok "target: ${line#PASS }" ;;
      "FAIL "*) check fail "target: ${line#FAIL }" ;;
    esac
  done <"$work/bench.md"
  grep -q '^PASS \|^FAIL ' "$work/bench.md" || check fail "the bench printed no target lines"
fi

summary
