#!/usr/bin/env bash
# Real-voice benchmark: intomo's pitch tracker against Praat, and how well the
# fitted hand speed follows the voice, on real recorded human voices (sung,
# hummed, acted, read) that Debian packages ship (bench/realvoices/voices.tsv;
# scripts/install-voices installs them).
#
# usage: bench/realvoices/run.sh INTOMO [OUT_DIR]
#
# INTOMO is the intomo executable to judge. OUT_DIR (default: a new directory
# under /tmp) receives, per voice ID: ID.wav (mono 16-bit, trimmed as the
# manifest says), ID.praat.csv, ID.contour.csv, ID.fit.glb, ID.traj.csv,
# ID.fit.json and ID.log (what intomo said); and per_file.tsv, summary.md.
# Environment: FIT_ARGS, extra options for `intomo fit` (e.g. "--segments 1");
# VOICES, another manifest; PRAAT, the praat program (default: praat).
#
# Prints the Markdown tables and one pass/FAIL line per target to stdout
# (score.py says how each number is defined); exits 0 when every target
# passes, 3 when one fails, 1 or 2 on an error.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
if [[ $# -lt 1 || $# -gt 2 ]]; then
  echo "usage: $0 INTOMO [OUT_DIR]" >&2
  exit 2
fi
intomo=$1
out=${2:-$(mktemp -d /tmp/intomo-realvoices.XXXXXX)}
manifest=${VOICES:-$here/voices.tsv}
praat=${PRAAT:-praat}
read -r -a fit_args <<<"${FIT_ARGS:-}"

[[ -x $intomo ]] || { echo "$0: $intomo is not executable" >&2; exit 1; }
[[ -f $manifest ]] || { echo "$0: no manifest $manifest" >&2; exit 1; }
for tool in sox soxi python3 "$praat"; do
  command -v "$tool" >/dev/null 2>&1 || {
    echo "$0: $tool not found (scripts/install-deps installs sox and praat)" >&2
    exit 1
  }
done
mkdir -p "$out"

tsv=$out/per_file.tsv
python3 "$here/score.py" header >"$tsv"
n=0
# Tabs are whitespace to read (empty fields would merge): split on \x1f.
while IFS=$'\x1f' read -r id group path trim_start trim_end package _licence _desc; do
  [[ -n $id ]] || continue
  [[ -f $path ]] || {
    echo "$0: $id: $path is missing; run scripts/install-voices (package $package)" >&2
    exit 1
  }
  wav=$out/$id.wav
  # Mono, 16-bit, trimmed to [trim_start, trim_end] when given; no dither
  # (sox dithers with a new random seed each run otherwise), so that the same
  # voice gives the same bytes and the same scores every run.
  trim=()
  if [[ -n $trim_start || -n $trim_end ]]; then
    trim=(trim "${trim_start:-0}")
    [[ -n $trim_end ]] && trim+=("=$trim_end")
  fi
  sox -V1 -D "$path" -b 16 -e signed-integer "$wav" remix - "${trim[@]}"
  dur=$(soxi -D "$wav")

  "$praat" --run "$here/praat_f0.praat" "$wav" "$out/$id.praat.csv" >"$out/$id.log" 2>&1 || {
    echo "$0: $id: praat failed (see $out/$id.log)" >&2
    exit 1
  }
  if ! "$intomo" contour "$wav" -o "$out/$id.contour.csv" >>"$out/$id.log" 2>&1; then
    echo "$id: intomo contour failed (see $out/$id.log)" >&2
    echo "time_s,f0_hz,voiced_prob,loudness_db,feature" >"$out/$id.contour.csv"
  fi
  fit_files=()
  if "$intomo" fit "$wav" -o "$out/$id.fit.glb" --csv "$out/$id.traj.csv" \
      --report "$out/$id.fit.json" -q "${fit_args[@]}" >>"$out/$id.log" 2>&1; then
    fit_files=("$out/$id.traj.csv" "$out/$id.fit.json")
  else
    echo "$id: intomo fit failed: $(tail -n 1 "$out/$id.log")" >&2
  fi
  python3 "$here/score.py" file "$id" "$group" "$dur" "$out/$id.praat.csv" \
    "$out/$id.contour.csv" "${fit_files[@]}" >>"$tsv"
  n=$((n + 1))
done < <(tail -n +2 "$manifest" | tr '\t' '\037')
[[ $n -gt 0 ]] || { echo "$0: $manifest lists no voices" >&2; exit 1; }

status=0
python3 "$here/score.py" summary "$tsv" | tee "$out/summary.md" || status=${PIPESTATUS[0]}
echo
echo "per-file scores: $tsv"
exit "$status"
