#!/usr/bin/env bash
# Whole-pipeline benchmark (issues 8 and 14): per-stage times inside one process,
# whole-process times of `intomo fit` against `aubiopitch -p yinfast` and
# Praat's To Pitch (ac), peak memory, fit time against the number of segments
# on real (synthesised) voices, and callgrind instruction counts per stage.
#
# usage: bench/pipeline.sh BUILD_DIR [OUT_DIR]
#
# BUILD_DIR holds intomo, synth-voice and bench_stage_timing (bench/stage_timing.c;
# $STAGE_TIMING overrides where it is). OUT_DIR (default: a new directory under
# /tmp) receives the voices, the clips, hyperfine's JSON, time -v logs and the
# callgrind profile; voices already in OUT_DIR are reused. Prints Markdown
# tables to stdout, progress to stderr.
#
# The voices: synth-voice, 44.1 kHz mono 16-bit, vowel a, 0.2 s of silence
# either side, an F0 baseline gliding 150 -> 130 Hz and one Gaussian accent of
# 3.5-5 semitones (0.35 s wide) every ~1.5 s, so that intomo's default
# segmentation finds one segment per accent (checked below with
# `intomo segment`): 1 s (1 accent), 3 s (2), 10 s (6), 60 s (40); and for the scaling
# table voices of exactly 1.5 s per accent.
#
# Environment: RUNS (hyperfine runs per command, default 11, at least 11),
# WARMUP (default 2), STAGE_RUNS (bench_stage_timing runs, default 7),
# SCALING (accent counts of the scaling voices, default "16 32 64"; empty skips them),
# CALLGRIND (0 skips the callgrind part; default 1), PEERS (0 skips aubiopitch
# and praat; default 1).
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
  echo "usage: $0 BUILD_DIR [OUT_DIR]" >&2
  exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
build=$(realpath "$1")
intomo=$build/intomo
synth=$build/synth-voice
stage=${STAGE_TIMING:-$build/bench_stage_timing}
for exe in "$intomo" "$synth" "$stage"; do
  [[ -x $exe ]] || { echo "$0: $exe is not executable" >&2; exit 1; }
done
out=${2:-$(mktemp -d /tmp/intomo-pipeline-bench.XXXXXX)}
mkdir -p "$out"
out=$(realpath "$out")
runs=${RUNS:-11}
warmup=${WARMUP:-2}
stage_runs=${STAGE_RUNS:-7}
scaling=${SCALING-16 32 64}
praat_script=$here/pitch/praat_pitch.praat
((runs >= 11)) || { echo "$0: RUNS must be at least 11" >&2; exit 2; }

have() { command -v "$1" >/dev/null 2>&1; }
note() { echo "$*" >&2; }
for tool in hyperfine jq /usr/bin/time; do
  have "$tool" || { echo "$0: $tool is needed" >&2; exit 1; }
done
peers=()
if [[ ${PEERS:-1} != 0 ]]; then
  if have aubiopitch; then peers+=(aubiopitch); else note "aubiopitch not found: skipped"; fi
  if have praat; then peers+=(praat); else note "praat not found: skipped"; fi
fi

# voice NAME FILE_S ACCENTS: FILE_S seconds in all (0.4 s of it silence),
# ACCENTS accents evenly spread over the voiced part.
voice() {
  local name=$1 file_s=$2 accents=$3 args=() i
  local voiced
  voiced=$(awk -v f="$file_s" 'BEGIN { printf "%.3f", f - 0.4 }')
  for ((i = 0; i < accents; i++)); do
    args+=(--accent "$(awk -v i="$i" -v d="$voiced" -v n="$accents" -v j=$(((i * 7) % 5)) \
      'BEGIN { printf "%.3f:%.2f:0.35", (i + 0.5) * d / n, 3.5 + 1.5 * j / 4 }')")
  done
  "$synth" -o "$out/$name.wav" --rate 44100 --vowel a --duration "$voiced" --pad 0.2 \
    --base-hz 150 --end-hz 130 "${args[@]}"
}

# cell TABLE ROW COLUMN: in the Markdown table file TABLE (its header first),
# the cell of the row whose first cell is ROW (an extended regular expression,
# matched whole) in the column headed COLUMN; nothing when there is none.
cell() {
  awk -F'|' -v row="$2" -v column="$3" '
    function trim(s) { gsub(/^ +| +$/, "", s); return s }
    NR == 1 { for (i = 2; i < NF; i++) if (trim($i) == column) c = i; next }
    c && trim($2) ~ ("^(" row ")$") { print trim($c); exit }' "$1"
}

segments_of() { # WAV -> the number of segments intomo's default segmentation finds
  "$intomo" segment "$1" | awk 'NR == 1 { for (i = 1; i <= NF; i++) if ($i ~ /^segments?$/) print $(i - 1) }'
}

# --- machine --------------------------------------------------------------------
os=$(awk -F= '$1 == "PRETTY_NAME" { gsub(/"/, "", $2); print $2 }' /etc/os-release 2>/dev/null || uname -s)
echo "### Machine"
echo
echo "- CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores;" \
  "RAM $(awk '/MemTotal/ { printf "%.0f GiB", $2 / 1048576 }' /proc/meminfo); $os; kernel $(uname -r)"
echo "- build: $build ($(awk -F= '/^CMAKE_BUILD_TYPE:/ { print $2 }' "$build/CMakeCache.txt" 2>/dev/null || echo '?'))," \
  "$(awk -F= '/^CMAKE_C_COMPILER:/ { print $2 }' "$build/CMakeCache.txt" 2>/dev/null | xargs -r basename)" \
  "$(gcc -dumpfullversion 2>/dev/null || true), Ceres $(dpkg-query -W -f '${Version}' libceres-dev 2>/dev/null || echo '?')"
echo "- peers: $(have aubiopitch && echo "aubio $(dpkg-query -W -f '${Version}' aubio-tools 2>/dev/null)"), $(have praat && praat --version | head -1), $(hyperfine --version)"
echo "- load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
# What a page touched the first time costs here (bench/page_faults.c): a
# whole process of intomo pays it for every page it uses.
if [[ -x $build/bench_page_faults ]]; then
  echo "- fresh memory (\`bench_page_faults 2000 5\`, median per 4 KiB page):" \
    "$("$build/bench_page_faults" 2000 5 | awk -F'|' 'NR > 2 { gsub(/ /, "", $3); gsub(/ /, "", $5);
      printf "%s%s %s us", (NR > 3 ? ", " : ""), ($3 == "none" ? "small pages" : "huge pages"), $5 }')"
fi
echo

# --- voices -----------------------------------------------------------------------
names=(voice1s voice3s voice10s voice60s)
names_scaling=()
declare -A file_s=([voice1s]=1 [voice3s]=3 [voice10s]=10 [voice60s]=60)
declare -A accents=([voice1s]=1 [voice3s]=2 [voice10s]=6 [voice60s]=40)
for n in $scaling; do
  names_scaling+=("accents$n")
  file_s[accents$n]=$(awk -v n="$n" 'BEGIN { printf "%.1f", 1.5 * n + 0.4 }')
  accents[accents$n]=$n
done
note "voices -> $out"
for name in "${names[@]}" "${names_scaling[@]}"; do
  [[ -s $out/$name.wav ]] || voice "$name" "${file_s[$name]}" "${accents[$name]}"
done

echo "### The voices (44.1 kHz mono, 16-bit; made by synth-voice as bench/pipeline.sh says)"
echo
echo "| file | length (s) | accents made | segments found (\`intomo segment\`) |"
echo "|---|---:|---:|---:|"
for name in "${names[@]}" "${names_scaling[@]}"; do
  echo "| $name.wav | ${file_s[$name]} | ${accents[$name]} | $(segments_of "$out/$name.wav") |"
done
echo

# --- stages in one process ------------------------------------------------------------
note "stage timing ($stage_runs runs each)"
mkdir -p "$out/take"
echo "### Stages inside one process (\`bench_stage_timing FILE $stage_runs --write OUT/take\`, median of $stage_runs runs)"
echo
echo "\"take\" is analyse + segment + fit + outputs (built and written): a live take's audio in memory to its clip on disk."
echo
first=1
for name in "${names[@]}"; do
  if ((first)); then "$stage" "$out/$name.wav" "$stage_runs" --write "$out/take"; first=0
  else "$stage" "$out/$name.wav" "$stage_runs" --no-header --write "$out/take"; fi
done | tee "$out/stages.md"
echo
take3=$(cell "$out/stages.md" 'voice3s\.wav' 'take: in memory to on disk (ms)')
if [[ -n $take3 ]]; then
  echo "3 s take: audio in memory → clip on disk $take3 ms (target ≤ 50 ms): $(awk -v t="$take3" 'BEGIN { print t <= 50 ? "PASS" : "FAIL" }')"
  echo
fi

# --- fit time against the number of segments, on voices ---------------------------------
if ((${#names_scaling[@]})); then
  note "scaling voices"
  echo "### Fit time against the number of segments, on voices of 1.5 s per accent (\`bench_stage_timing FILE 3\`)"
  echo
  first=1
  for name in "${names_scaling[@]}"; do
    if ((first)); then "$stage" "$out/$name.wav" 3; first=0
    else "$stage" "$out/$name.wav" 3 --no-header; fi
  done | tee "$out/scaling.md"
  echo
fi

# --- the same on synthetic chains (bench/fit_scaling.c, `make bench`) ------------------------
if [[ -x $build/bench_fit_scaling ]]; then
  note "bench_fit_scaling 7"
  echo "### Fit time against the number of segments, synthetic chains (\`bench_fit_scaling 7\`)"
  echo
  "$build/bench_fit_scaling" 7 | tee "$out/fit_scaling.md"
  echo
fi

# --- whole process: intomo fit against the peers --------------------------------------------
cmd_for() { # TOOL NAME
  local f=$out/$2.wav
  case $1 in
    intomo) echo "$intomo fit $f -o $out/$2.glb --csv $out/$2.csv -q" ;;
    aubiopitch) echo "aubiopitch -p yinfast -i $f" ;;
    praat) echo "praat --run $praat_script $f $out/$2.praat.csv 60 800" ;;
  esac
}
tools=(intomo "${peers[@]}")
for name in "${names[@]}"; do
  for tool in "${tools[@]}"; do
    note "hyperfine: $tool on $name ($warmup warm-up, $runs runs)"
    hyperfine --shell=none --warmup "$warmup" --runs "$runs" --style none \
      --export-json "$out/hf-$tool-$name.json" "$(cmd_for "$tool" "$name")" >/dev/null 2>&1 ||
      { note "hyperfine failed: $(cmd_for "$tool" "$name")"; rm -f "$out/hf-$tool-$name.json"; }
  done
done
# hyperfine's per-run times as one line of seconds
times_of() { jq -r '.results[0].times | map(tostring) | join(" ")' "$1"; }
cpu_of() { jq -r '.results[0].user + .results[0].system' "$1"; } # mean user + system, s
median_of() { tr ' ' '\n' | sort -g | awk '{ v[NR] = $1 } END { print NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

echo "### Whole process (hyperfine $(hyperfine --version | awk '{ print $2 }'), \`--shell=none\`, $warmup warm-up runs, $runs runs, stdout to /dev/null)"
echo
echo "Commands: \`intomo fit FILE -o OUT.glb --csv OUT.csv -q\`, \`aubiopitch -p yinfast -i FILE\`,"
echo "\`praat --run bench/pitch/praat_pitch.praat FILE OUT.csv 60 800\`. \"ratio\" is intomo's median over the"
echo "peer's median on the same file; \"run-pair ratio\" is the median of the $runs ratios of the i-th intomo"
echo "run to the i-th peer run (hyperfine runs each command's runs back to back). \"CPU\" is hyperfine's mean"
echo "user + system time, less sensitive than wall-clock time to other work on the machine."
echo
echo "| file | intomo fit median (ms) | min–max (ms) | CPU (ms) | peer | peer median (ms) | min–max (ms) | CPU (ms) | ratio | run-pair ratio | CPU ratio |"
echo "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"
: >"$out/ratios.tsv"
for name in "${names[@]}"; do
  mine=$out/hf-intomo-$name.json
  [[ -s $mine ]] || continue
  mt=$(times_of "$mine")
  mm=$(median_of <<<"$mt")
  mrange=$(tr ' ' '\n' <<<"$mt" | sort -g | awk 'NR == 1 { a = $1 } { b = $1 } END { printf "%.1f–%.1f", 1e3 * a, 1e3 * b }')
  if ((${#peers[@]} == 0)); then
    printf '| %s | %.1f | %s | %.1f | – | – | – | – | – | – | – |\n' "$name" "$(awk -v m="$mm" 'BEGIN { print 1e3 * m }')" "$mrange" "$(awk -v m="$(cpu_of "$mine")" 'BEGIN { print 1e3 * m }')"
  fi
  for peer in "${peers[@]}"; do
    theirs=$out/hf-$peer-$name.json
    [[ -s $theirs ]] || continue
    pt=$(times_of "$theirs")
    pm=$(median_of <<<"$pt")
    prange=$(tr ' ' '\n' <<<"$pt" | sort -g | awk 'NR == 1 { a = $1 } { b = $1 } END { printf "%.1f–%.1f", 1e3 * a, 1e3 * b }')
    pair=$(paste <(tr ' ' '\n' <<<"$mt") <(tr ' ' '\n' <<<"$pt") | awk '{ print $1 / $2 }' | tr '\n' ' ' | median_of)
    ratio=$(awk -v a="$mm" -v b="$pm" 'BEGIN { printf "%.3f", a / b }')
    mc=$(cpu_of "$mine") pc=$(cpu_of "$theirs")
    cratio=$(awk -v a="$mc" -v b="$pc" 'BEGIN { printf "%.3f", a / b }')
    printf '%s\t%s\t%s\t%.3f\t%s\n' "$name" "$peer" "$ratio" "$pair" "$cratio" >>"$out/ratios.tsv"
    printf '| %s | %.1f | %s | %.1f | %s | %.1f | %s | %.1f | %s | %.3f | %s |\n' "$name" \
      "$(awk -v m="$mm" 'BEGIN { print 1e3 * m }')" "$mrange" "$(awk -v m="$mc" 'BEGIN { print 1e3 * m }')" \
      "$([[ $peer == aubiopitch ]] && echo 'aubiopitch -p yinfast' || echo 'praat To Pitch (ac)')" \
      "$(awk -v m="$pm" 'BEGIN { print 1e3 * m }')" "$prange" "$(awk -v m="$pc" 'BEGIN { print 1e3 * m }')" \
      "$ratio" "$pair" "$cratio"
  done
done
echo

# --- peak memory ---------------------------------------------------------------------------
note "peak memory (/usr/bin/time -v)"
rss_of() { # LOG -> MiB
  awk -F: '/Maximum resident set size/ { printf "%.1f", $2 / 1024 }' "$1"
}
echo "### Peak memory (\`/usr/bin/time -v COMMAND\`, maximum resident set size)"
echo
echo "| file | intomo fit (MiB) |$(for p in "${peers[@]}"; do printf ' %s (MiB) |' "$p"; done)"
echo "|---|---:|$(for p in "${peers[@]}"; do printf -- '---:|'; done)"
for name in "${names[@]}"; do
  row="| $name |"
  for tool in "${tools[@]}"; do
    # shellcheck disable=SC2046
    /usr/bin/time -v -o "$out/time-$tool-$name.log" $(cmd_for "$tool" "$name") >/dev/null 2>&1 || true
    row+=" $(rss_of "$out/time-$tool-$name.log") |"
  done
  echo "$row"
done
echo

# --- callgrind -------------------------------------------------------------------------------
if [[ ${CALLGRIND:-1} != 0 ]] && have valgrind && have callgrind_annotate; then
  note "callgrind: intomo fit on voice10s"
  cg=$out/callgrind.voice10s.out
  rm -f "$cg"
  valgrind --tool=callgrind --callgrind-out-file="$cg" \
    "$intomo" fit "$out/voice10s.wav" -o "$out/cg.glb" --csv "$out/cg.csv" -v \
    >"$out/callgrind.stdout" 2>"$out/callgrind.stderr"
  callgrind_annotate --inclusive=yes --threshold=100 "$cg" >"$out/callgrind.inclusive.txt" 2>/dev/null
  total=$(awk '/PROGRAM TOTALS/ { gsub(",", "", $1); print $1; exit }' "$out/callgrind.inclusive.txt")
  ir_of() { # FUNCTION -> inclusive Ir
    awk -v fn="$1" '{ for (i = 2; i <= NF; i++) if ($i ~ ("[:]" fn "$") || $i == fn) { v = $1; gsub(",", "", v); print v; exit } }' \
      "$out/callgrind.inclusive.txt"
  }
  echo "### Instructions, \`intomo fit voice10s.wav -o OUT.glb --csv OUT.csv\` (valgrind --tool=callgrind, callgrind_annotate --inclusive=yes)"
  echo
  echo "Iterations under callgrind: $(grep -o '[0-9]* iterations' "$out/callgrind.stdout" | head -1) (the same as natively unless Ceres's 10 s limit cut it short)."
  echo
  echo "| stage | function | instructions (inclusive) | share of the process |"
  echo "|---|---|---:|---:|"
  # awk's printf has no thousands separator everywhere: group the digits by hand
  commas='function c(n,  s, r) { s = sprintf("%d", n); r = ""; while (length(s) > 3) { r = "," substr(s, length(s) - 2) r; s = substr(s, 1, length(s) - 3) } return s r }'
  staged=0
  for pair in "decode:intomo_audio_decode_file_with" "analyse:intomo_contour_analyse" \
    "  F0 search, YIN + Viterbi (in analyse):intomo_pitch_run" \
    "segment:intomo_segment_find" "fit:intomo_fit" "  of which Ceres:intomo_fit_ceres_solve" \
    "export, glTF:intomo_export_gltf_add" "export, CSV:intomo_export_csv_memory" \
    "export, write files:intomo_output_set_commit"; do
    label=${pair%%:*} fn=${pair#*:}
    ir=$(ir_of "$fn")
    [[ -n $ir ]] || continue
    [[ $label == " "* ]] || staged=$((staged + ir))
    awk -v l="$label" -v f="$fn" -v ir="$ir" -v t="$total" \
      "$commas"' BEGIN { printf "| %s | `%s` | %s | %.1f %% |\n", l, f, c(ir), 100 * ir / t }'
  done
  awk -v s="$staged" -v t="$total" "$commas"' BEGIN {
    printf "| everything else (start-up, dynamic linking, static initialisers, argument parsing, exit) | | %s | %.1f %% |\n", c(t - s), 100 * (t - s) / t
    printf "| **whole process** | | **%s** | 100 %% |\n", c(t) }'
  echo
  echo "The ten most expensive functions by their own (exclusive) instructions:"
  echo
  echo '```'
  callgrind_annotate --threshold=100 "$cg" >"$out/callgrind.exclusive.txt" 2>/dev/null || true
  awk '/file:function/ { on = 1; getline; next } on && NF && n < 10 { print substr($0, 1, 150); n++ }' \
    "$out/callgrind.exclusive.txt"
  echo '```'
  echo
fi

# --- done-when ------------------------------------------------------------------------------
echo "### Done-when (issues 8, 14 and 22)"
echo
echo "| target | measured | result |"
echo "|---|---|---|"
verdict() { awk -v c="$1" 'BEGIN { print c ? "pass" : "**FAIL**" }'; }
r=$(awk -F'\t' '$1 == "voice10s" && $2 == "aubiopitch" { print $3 }' "$out/ratios.tsv")
if [[ -n $r ]]; then
  pr=$(awk -F'\t' '$1 == "voice10s" && $2 == "aubiopitch" { print $4 }' "$out/ratios.tsv")
  cr=$(awk -F'\t' '$1 == "voice10s" && $2 == "aubiopitch" { print $5 }' "$out/ratios.tsv")
  echo "| \`intomo fit\` on the 10 s voice ≤ 0.30 × \`aubiopitch -p yinfast\` (median ratio ≤ 0.30; issue 14) | ratio $r (run-pair $pr, CPU $cr) | $(verdict "$(awk -v r="$r" 'BEGIN { print r <= 0.30 }')") |"
  echo "| the same ≤ 0.20 × (median of the paired runs' ratios ≤ 0.20; issue 22) | run-pair $pr (ratio $r, CPU $cr) | $(verdict "$(awk -v r="$pr" 'BEGIN { print r <= 0.20 }')") |"
fi
if [[ -n ${take3:-} ]]; then
  echo "| 3 s take: audio in memory → clip on disk ≤ 50 ms (issue 14) | $take3 ms | $(verdict "$(awk -v t="$take3" 'BEGIN { print t <= 50 }')") |"
fi
fit60=$(cell "$out/stages.md" 'voice60s\.wav' 'fit (ms)')
if [[ -n $fit60 ]]; then
  seg60=$(cell "$out/stages.md" 'voice60s\.wav' segments)
  it60=$(cell "$out/stages.md" 'voice60s\.wav' iterations)
  echo "| 60 s voice, ≈ 40 segments: fit < 100 ms | $fit60 ms ($seg60 segments, $it60 iterations) | $(verdict "$(awk -v f="$fit60" 'BEGIN { print f < 100 }')") |"
fi
if [[ -s $out/scaling.md ]]; then
  f32=$(cell "$out/scaling.md" 'accents32\.wav' 'fit (ms)')
  f64=$(cell "$out/scaling.md" 'accents64\.wav' 'fit (ms)')
  if [[ -n $f32 && -n $f64 ]]; then
    echo "| fit time, 64 segments ≤ 2.5 × 32 segments (voices) | $f64 ms vs 2.5 × $f32 ms = $(awk -v a="$f32" 'BEGIN { printf "%.1f", 2.5 * a }') ms (ratio $(awk -v a="$f32" -v b="$f64" 'BEGIN { printf "%.2f", b / a }')) | $(verdict "$(awk -v a="$f32" -v b="$f64" 'BEGIN { print b <= 2.5 * a }')") |"
  fi
fi
if [[ -s $out/fit_scaling.md ]]; then
  s32=$(cell "$out/fit_scaling.md" 32 'fit median (ms)')
  s64=$(cell "$out/fit_scaling.md" 64 'fit median (ms)')
  if [[ -n $s32 && -n $s64 ]]; then
    echo "| fit time, 64 segments ≤ 2.5 × 32 segments (synthetic chains, \`bench_fit_scaling\`) | $s64 ms vs 2.5 × $s32 ms = $(awk -v a="$s32" 'BEGIN { printf "%.1f", 2.5 * a }') ms (ratio $(awk -v a="$s32" -v b="$s64" 'BEGIN { printf "%.2f", b / a }')) | $(verdict "$(awk -v a="$s32" -v b="$s64" 'BEGIN { print b <= 2.5 * a }')") |"
  fi
fi
if [[ -s $out/time-intomo-voice60s.log ]]; then
  m=$(rss_of "$out/time-intomo-voice60s.log")
  echo "| peak memory of \`intomo fit\` on the 60 s voice < 64 MB | $m MiB | $(verdict "$(awk -v m="$m" 'BEGIN { print m * 1.048576 < 64 }')") |"
fi
echo
note "results in $out"
