#!/usr/bin/env bash
# Pitch-tracker benchmark (issue 4): accuracy of `intomo contour` and of
# Praat's To Pitch (ac) on a synthesised corpus with a known F0, and the
# whole-process time of `intomo contour` against `aubiopitch -p yinfast`.
#
# usage: bench/pitch/run.sh INTOMO [OUT_DIR]
#
# INTOMO is the intomo executable to judge. The synthesiser is taken from
# $SYNTH_VOICE, else from beside INTOMO (the same build dir). OUT_DIR
# (default: a new directory under /tmp) receives the corpus, every tracker's
# output, the scores (scores.tsv, per_file.tsv) and the timing (timing.csv).
# Peers: praat (Debian `praat`) and aubiopitch (Debian `aubio-tools`); a
# missing peer is skipped with a note. hyperfine is used for the timing when
# installed, otherwise a bash loop with `date +%s%N`.
# Environment: RUNS (timed runs per command, default 11), WARMUP (default 2).
#
# Prints to stdout: the accuracy table (Markdown), a diagnostics table, the
# done-when check for intomo, and the timing table.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
  echo "usage: $0 INTOMO [OUT_DIR]" >&2
  exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
intomo=$(realpath "$1")
[[ -x $intomo ]] || { echo "$0: $1 is not executable" >&2; exit 1; }
synth=${SYNTH_VOICE:-$(dirname "$intomo")/synth-voice}
[[ -x $synth ]] || { echo "$0: no synth-voice at $synth (set SYNTH_VOICE)" >&2; exit 1; }
out=${2:-$(mktemp -d /tmp/intomo-pitch-bench.XXXXXX)}
mkdir -p "$out"
out=$(realpath "$out")
runs=${RUNS:-11}
warmup=${WARMUP:-2}
groups=(clean noisy low high consonants)

have() { command -v "$1" >/dev/null 2>&1; }
note() { echo "$*" >&2; }

note "corpus -> $out/corpus"
rm -rf "$out/corpus"
"$here/make_voices.sh" "$synth" "$out/corpus" 2>/dev/null

# Trackers: name|how. intomo runs with its defaults (60-800 Hz). Praat runs
# twice: with the same 60-800 Hz range as intomo (the reference for the
# done-when targets) and with its own defaults 75-600 Hz.
trackers=(intomo)
if have praat; then
  trackers+=(praat-60-800 praat-75-600)
else
  note "praat not found: Praat rows skipped (apt-get install praat)"
fi

run_tracker() { # TRACKER WAV TRUTH OUT.csv
  local tracker=$1 wav=$2 truth=$3 csv=$4 frames
  case $tracker in
    intomo)
      if ! "$intomo" contour "$wav" -o "$csv" 2>"$csv.err"; then
        note "intomo contour failed on $wav: $(cat "$csv.err")"
        echo "time_s,f0_hz" >"$csv"
      fi
      ;;
    praat-*)
      local range=${tracker#praat-}
      praat --run "$here/praat_pitch.praat" "$wav" "$csv.frames" "${range%-*}" "${range#*-}"
      frames=$(($(wc -l <"$truth") - 1))
      awk -v frames="$frames" -f "$here/to_grid.awk" "$csv.frames" >"$csv"
      ;;
  esac
}

: >"$out/scores.tsv"
: >"$out/per_file.tsv"
for tracker in "${trackers[@]}"; do
  note "tracking: $tracker"
  args=()
  for g in "${groups[@]}"; do
    mkdir -p "$out/$tracker/$g"
    args+=("group=$g")
    for truth in "$out/corpus/$g"/*.truth.csv; do
      name=$(basename "$truth" .truth.csv)
      est="$out/$tracker/$g/$name.csv"
      run_tracker "$tracker" "$out/corpus/$g/$name.wav" "$truth" "$est"
      args+=("$truth" "$est")
    done
  done
  awk -f "$here/score.awk" -v detail="$out/per_file.tsv" "tracker=$tracker" "${args[@]}" \
    >>"$out/scores.tsv"
done

# --- tables -----------------------------------------------------------------
order() { # sort scores.tsv rows by group order, then tracker order
  awk -F'\t' -v groups="${groups[*]}" -v trackers="${trackers[*]}" '
    BEGIN { ng = split(groups, G, " "); nt = split(trackers, T, " ") }
    { row[$2 SUBSEP $1] = $0 }
    END { for (g = 1; g <= ng; g++) for (t = 1; t <= nt; t++)
            if ((G[g] SUBSEP T[t]) in row) print row[G[g] SUBSEP T[t]] }' "$out/scores.tsv"
}

echo "### Accuracy (10 ms frames; truth from synth-voice --f0-out)"
echo
echo "| group | tracker | files | frames | GPE % | median fine error (cents) | voicing recall % | false alarms % |"
echo "|---|---|---:|---:|---:|---:|---:|---:|"
order | awk -F'\t' '{ printf "| %s | %s | %d | %d | %s | %s | %s | %s |\n", $2, $1, $3, $4, $5, $6, $7, $8 }'
echo
echo "### Diagnostics"
echo
echo "| group | tracker | both voiced | gross: x2 / x1/2 / other | fine bias (cents, signed median) | fine p95 (cents) | recall, ramps excluded % | false alarms / unvoiced frames scored |"
echo "|---|---|---:|---:|---:|---:|---:|---:|"
order | awk -F'\t' '{ printf "| %s | %s | %d | %d / %d / %d | %s | %s | %s | %d / %d |\n", $2, $1, $9, $11, $12, $13, $14, $15, $16, $19, $18 }'
echo
if printf '%s\n' "${trackers[@]}" | grep -qx praat-60-800; then
  echo "### Done-when check for intomo (Praat reference: praat-60-800, the same F0 range)"
  echo
  echo "| group | GPE <= 0.5 % | fine <= 5 cents | fine <= Praat's | false alarms <= 3 % |"
  echo "|---|---|---|---|---|"
  awk -F'\t' -v groups="${groups[*]}" '
    function ok(c) { return c ? "pass" : "**FAIL**" }
    { v[$1, $2, "gpe"] = $5; v[$1, $2, "fine"] = $6; v[$1, $2, "fa"] = $8 }
    END { n = split(groups, G, " ")
      for (i = 1; i <= n; i++) { g = G[i]
        gpe = v["intomo", g, "gpe"]; fine = v["intomo", g, "fine"]; fa = v["intomo", g, "fa"]
        pf = v["praat-60-800", g, "fine"]
        printf "| %s | %s (%s) | %s (%s) | %s (%s vs %s) | %s (%s) |\n", g,
          ok(gpe != "nan" && gpe + 0 <= 0.5), gpe, ok(fine != "nan" && fine + 0 <= 5), fine,
          ok(fine != "nan" && (pf == "nan" || fine + 0 <= pf + 0)), fine, pf,
          ok(fa != "nan" && fa + 0 <= 3), fa } }' "$out/scores.tsv"
  echo
fi

# --- timing -------------------------------------------------------------------
file10=$out/corpus/timing/voice10s.wav
note "timing on $file10 ($runs runs each, $warmup warm-up)"
names=(intomo)
cmds=("$intomo contour $file10")
if have aubiopitch; then
  names+=(aubiopitch-yinfast)
  cmds+=("aubiopitch -p yinfast -i $file10")
else
  note "aubiopitch not found: timing peer skipped (apt-get install aubio-tools)"
fi
if have praat; then
  names+=(praat-60-800)
  cmds+=("praat --run $here/praat_pitch.praat $file10 $out/timing-praat.csv 60 800")
fi
# Output to /dev/null throughout (hyperfine discards stdout by default).
echo "name,median_s,min_s,max_s,runs" >"$out/timing.csv"
if have hyperfine; then
  timer="hyperfine $(hyperfine --version | awk '{print $2}'), --shell=none, $warmup warm-up runs, $runs runs, stdout to /dev/null"
  for i in "${!cmds[@]}"; do
    hyperfine --shell=none --warmup "$warmup" --runs "$runs" --style none \
      --export-csv "$out/timing-$i.csv" "${cmds[$i]}" >/dev/null 2>&1 ||
      { note "hyperfine failed on: ${cmds[$i]}"; continue; }
    # hyperfine CSV: command,mean,stddev,median,user,system,min,max
    awk -F, -v name="${names[$i]}" -v runs="$runs" 'NR == 2 { printf "%s,%.6f,%.6f,%.6f,%d\n", name, $4, $7, $8, runs }' \
      "$out/timing-$i.csv" >>"$out/timing.csv"
  done
else
  timer="bash loop with date +%s%N, $warmup warm-up runs, $runs runs, stdout to /dev/null"
  for i in "${!cmds[@]}"; do
    # shellcheck disable=SC2086
    for ((w = 0; w < warmup; w++)); do ${cmds[$i]} >/dev/null 2>&1; done
    times=()
    for ((r = 0; r < runs; r++)); do
      t0=$(date +%s%N)
      # shellcheck disable=SC2086
      ${cmds[$i]} >/dev/null 2>&1
      t1=$(date +%s%N)
      times+=($((t1 - t0)))
    done
    printf '%s\n' "${times[@]}" | sort -n | awk -v name="${names[$i]}" -v runs="$runs" \
      '{ v[NR] = $1 } END { m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
         printf "%s,%.6f,%.6f,%.6f,%d\n", name, m / 1e9, v[1] / 1e9, v[NR] / 1e9, runs }' \
      >>"$out/timing.csv"
  done
fi
echo "### Whole-process time on the 10 s, 44.1 kHz file ($timer)"
echo
echo "| command | median (ms) | min (ms) | max (ms) | vs aubiopitch -p yinfast |"
echo "|---|---:|---:|---:|---:|"
awk -F, 'NR > 1 { n++; name[n] = $1; med[n] = $2; mn[n] = $3; mx[n] = $4; if ($1 == "aubiopitch-yinfast") ref = $2 }
  END { for (i = 1; i <= n; i++) {
          cmd = name[i] == "intomo" ? "intomo contour FILE > /dev/null" : \
                name[i] == "aubiopitch-yinfast" ? "aubiopitch -p yinfast -i FILE > /dev/null" : \
                "praat --run praat_pitch.praat FILE OUT.csv 60 800"
          ratio = ref > 0 ? sprintf("%.2fx", med[i] / ref) : "-"
          printf "| `%s` | %.1f | %.1f | %.1f | %s |\n", cmd, 1000 * med[i], 1000 * mn[i], 1000 * mx[i], ratio } }' "$out/timing.csv"
echo
note "results in $out (scores.tsv, per_file.tsv, timing.csv)"
