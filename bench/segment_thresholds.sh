#!/usr/bin/env bash
# Segmenter threshold benchmark: how well does `intomo segment` count accents
# for a grid of --min-prominence / --min-prominence-fraction / --min-distance?
#
# usage: bench/segment_thresholds.sh INTOMO SYNTH_VOICE [OUT_DIR]
#
# Generates a fixed, seeded set of 90 synthetic voices (deterministic: an own
# Lehmer RNG in awk, so mawk and gawk give the same set), 3 noise levels
# (clean, 20 dB, 10 dB SNR) x 3 distractor groups x 10 voices:
#   none     accents on a flat or declining baseline;
#   ripple   plus 1-2 small bumps (0.3-0.8 st, 0.06-0.12 s wide) on the flat
#            baseline before, between or after the accents;
#   vibrato  the whole F0 track (written as an --f0-in CSV) wobbles at
#            4.5-6 Hz, +-0.2..0.35 st.
# In each cell: 1..5 accents, twice each, once on a flat baseline and once on
# a declining one (1-4 st over the voice). Accent heights 2-8 st, widths
# (FWHM) 0.12-0.35 s; the centres of neighbouring accents are
# (W1+W2)/2 + (1.0..1.5) x max(W1,W2) apart, so there is at least one width of
# baseline between their half-height edges. Baselines 90-300 Hz (log-uniform),
# vowels a/u/o/i in turn. The true accent time is pad + accent time.
#
# Then runs `INTOMO segment --json` on every voice for
#   min-prominence in {0.5,0.75,1,1.5,2,3} x fraction in {0,0.05,0.1,0.15,0.25}
#   (fraction 0 is passed as 0.001, since 0 means the default), min-distance
#   and min-segment at their defaults (0.15, 0.10);
# then for the best (prominence, fraction) pair, min-distance in
#   {0.08, 0.15, 0.25}.
# Scores: exact-count accuracy (% of voices whose peak count equals the true
# accent count), mean |count error|, and over exact-count voices the mean
# |peak time - true accent time| (peaks and accents matched in time order).
# Also measures the F0 tracker per voice (`INTOMO contour` against the
# synthesiser's --f0-out truth): gross pitch errors (|error| > 20 %) and
# voicing misses.
#
# Prints a Markdown report to stdout and writes it to
# OUT_DIR/segment_thresholds.md (OUT_DIR defaults to a new mktemp directory);
# OUT_DIR keeps the voices (voices/), the raw per-run results (results.tsv)
# and the per-voice tracker measurements (tracker.tsv).
# Parallel jobs: $JOBS (default: nproc).
set -euo pipefail

if [[ $# -lt 2 || $# -gt 3 || "${1:-}" == -h || "${1:-}" == --help ]]; then
  echo "usage: $0 INTOMO SYNTH_VOICE [OUT_DIR]" >&2
  exit 2
fi

abs() { case "$1" in /*) printf '%s\n' "$1" ;; *) printf '%s/%s\n' "$PWD" "$1" ;; esac; }
INTOMO=$(abs "$1")
SYNTH=$(abs "$2")
OUT_DIR=${3:-$(mktemp -d "${TMPDIR:-/tmp}/segment_thresholds.XXXXXX")}
mkdir -p "$OUT_DIR"
OUT_DIR=$(cd "$OUT_DIR" && pwd)
JOBS=${JOBS:-$(nproc 2>/dev/null || echo 2)}
for b in "$INTOMO" "$SYNTH"; do
  [[ -x "$b" ]] || { echo "$0: not executable: $b" >&2; exit 2; }
done

PROMS="0.5 0.75 1 1.5 2 3"
FRACS="0 0.05 0.1 0.15 0.25"
DISTS="0.08 0.15 0.25"
DEFAULT_DIST=0.15
DEFAULT_SEG=0.10
SEED=20250101

VOICES="$OUT_DIR/voices"
RUNS="$OUT_DIR/runs"
rm -rf "$VOICES" "$RUNS"
mkdir -p "$VOICES" "$RUNS"
export INTOMO SYNTH VOICES RUNS DEFAULT_SEG

# ---------------------------------------------------------------- voice set
# manifest.tsv: id noise distractor glide base_hz end_hz vowel n_true
#               true_times(file s, comma list) synth_args(space separated)
(cd "$VOICES" && awk -v seed="$SEED" '
function rnd() { state = (state * 16807) % 2147483647; return state / 2147483647 }
function uni(a, b) { return a + (b - a) * rnd() }
function gauss_st(t, c, h, w,   s) { s = w / 2.3548200450309493; return h * exp(-0.5 * (t - c) * (t - c) / (s * s)) }
BEGIN {
  state = seed % 2147483646 + 1
  for (k = 0; k < 10; k++) rnd()
  split("clean 20 10", noise, " ")
  split("none ripple vibrato", dis, " ")
  split("a u o i", vow, " ")
  OFS = "\t"
  id = 0
  for (cell = 0; cell < 9; cell++) {
    nz = noise[cell % 3 + 1]; ds = dis[int(cell / 3) + 1]
    for (j = 0; j < 10; j++) {
      id++
      name = sprintf("v%03d", id)
      n = 1 + j % 5
      glide = int(j / 5)
      base = 90 * exp(log(300 / 90) * rnd())
      endhz = glide ? base * 2 ^ (-uni(1, 4) / 12) : base
      vowel = vow[(id - 1) % 4 + 1]
      pad = uni(0.15, 0.30)
      for (a = 1; a <= n; a++) { H[a] = uni(2, 8); W[a] = uni(0.12, 0.35) }
      lead = uni(0.25, 0.45) + W[1]
      C[1] = lead
      for (a = 2; a <= n; a++) {
        wm = W[a] > W[a - 1] ? W[a] : W[a - 1]
        C[a] = C[a - 1] + (W[a] + W[a - 1]) / 2 + uni(1.0, 1.5) * wm
      }
      tail = uni(0.25, 0.45) + W[n]
      dur = C[n] + tail
      # candidate ripple places on flat baseline: before, between, after
      nr = 0
      if (ds == "ripple") {
        nc = 0
        cand[++nc] = (lead - W[1]) * uni(0.45, 0.7)
        for (a = 2; a <= n; a++) cand[++nc] = (C[a - 1] + C[a]) / 2 + uni(-0.02, 0.02)
        cand[++nc] = dur - (tail - W[n]) * uni(0.45, 0.7)
        want = 1 + (rnd() < 0.5)
        if (want > nc) want = nc
        for (r = 1; r <= want; r++) {
          pick = 1 + int(rnd() * nc); if (pick > nc) pick = nc
          RT[r] = cand[pick]; RH[r] = uni(0.3, 0.8); RW[r] = uni(0.06, 0.12)
          cand[pick] = cand[nc]; nc--
          nr++
        }
      }
      times = ""
      for (a = 1; a <= n; a++) times = times (a > 1 ? "," : "") sprintf("%.3f", pad + C[a])
      args = sprintf("-o %s.wav --f0-out %s.truth.csv --rate 22050 --pad %.3f --vowel %s", name, name, pad, vowel)
      if (nz != "clean") args = args sprintf(" --noise-snr-db %s --seed %d", nz, id)
      if (ds == "vibrato") {
        f = uni(4.5, 6); A = uni(0.2, 0.35); ph = uni(0, 6.283185307179586)
        csv = name ".f0in.csv"
        print "time_s,f0_hz" > csv
        for (k = 0; k * 0.005 <= dur + 1e-9; k++) {
          t = k * 0.005
          st = (glide ? 12 * log(endhz / base) / log(2) * t / dur : 0) + A * sin(6.283185307179586 * f * t + ph)
          for (a = 1; a <= n; a++) st += gauss_st(t, C[a], H[a], W[a])
          printf "%.3f,%.4f\n", t, base * 2 ^ (st / 12) > csv
        }
        close(csv)
        args = args sprintf(" --f0-in %s --duration %.3f", csv, dur)
        extra = sprintf("vibrato %.2fHz +-%.2fst", f, A)
      } else {
        args = args sprintf(" --duration %.3f --base-hz %.2f --end-hz %.2f", dur, base, endhz)
        for (a = 1; a <= n; a++) args = args sprintf(" --accent %.3f:%.2f:%.3f", C[a], H[a], W[a])
        extra = ""
        for (r = 1; r <= nr; r++) {
          args = args sprintf(" --accent %.3f:%.2f:%.3f", RT[r], RH[r], RW[r])
          extra = extra (r > 1 ? "," : "") sprintf("ripple %.2fst@%.3f", RH[r], pad + RT[r])
        }
      }
      hs = ""
      for (a = 1; a <= n; a++) hs = hs (a > 1 ? "," : "") sprintf("%.1f", H[a])
      print name, nz, ds, glide, sprintf("%.1f", base), sprintf("%.1f", endhz), vowel, n, times, hs, (extra == "" ? "-" : extra), args > "manifest.tsv"
    }
  }
}')

# ----------------------------------------------------------- configurations
# configs.tsv: label prom frac_passed dist
{
  for p in $PROMS; do
    for f in $FRACS; do
      fp=$f; [[ $f == 0 ]] && fp=0.001
      printf 'p%s_f%s_d%s\t%s\t%s\t%s\n' "$p" "$f" "$DEFAULT_DIST" "$p" "$fp" "$DEFAULT_DIST"
    done
  done
} >"$OUT_DIR/configs.tsv"

# One voice: synthesise, measure the tracker, segment with every config.
# Appends to runs/ID.tsv: id label n_true n_found peak_times
# and writes runs/ID.trk: id voiced_true gross_errors voicing_misses false_voiced
run_voice() {
  local line=$1 cfgs=$2
  local id noise dis glide base endhz vowel n times hs extra args
  IFS=$'\t' read -r id noise dis glide base endhz vowel n times hs extra args <<<"$line"
  cd "$VOICES"
  if [[ ! -f "$id.wav" ]]; then
    # shellcheck disable=SC2086
    "$SYNTH" $args >/dev/null
    "$INTOMO" contour "$id.wav" -o "$id.contour.csv" >/dev/null 2>&1 || : >"$id.contour.csv"
    awk -F, -v id="$id" '
      FNR == 1 { next }
      NR == FNR { tt[sprintf("%.2f", $1)] = $2; next }
      { k = sprintf("%.2f", $1); t = (k in tt) ? tt[k] + 0 : 0; e = $2 + 0
        if (t > 0) { nv++; if (e <= 0) miss++; else if (e > 1.2 * t || e < t / 1.2) gross++ }
        else if (e > 0) fv++ }
      END { printf "%s\t%d\t%d\t%d\t%d\n", id, nv, gross, miss, fv }' \
      "$id.truth.csv" "$id.contour.csv" >"$RUNS/$id.trk"
  fi
  local label p f d out
  while IFS=$'\t' read -r label p f d; do
    if out=$("$INTOMO" segment "$id.wav" --json --min-prominence "$p" \
          --min-prominence-fraction "$f" --min-distance "$d" --min-segment "$DEFAULT_SEG" 2>&1); then
      printf '%s\n' "$out" | awk -v id="$id" -v label="$label" -v n="$n" '
        { s = s $0 " " }
        END {
          i = index(s, "\"peaks\""); s = substr(s, i); j = index(s, "]"); s = substr(s, 1, j)
          c = 0; tl = ""
          while ((k = index(s, "\"time_s\"")) > 0) {
            s = substr(s, k + 8); sub(/^[ \t]*:[ \t]*/, "", s)
            match(s, /^[-0-9.eE+]+/); tl = tl (c ? "," : "") sprintf("%.3f", substr(s, 1, RLENGTH) + 0); c++
          }
          printf "%s\t%s\t%d\t%d\t%s\n", id, label, n, c, (c ? tl : "-")
        }' >>"$RUNS/$id.tsv"
    else
      printf '%s\t%s\t%d\t%d\t%s\n' "$id" "$label" "$n" -1 "error" >>"$RUNS/$id.tsv"
    fi
  done <"$cfgs"
}
export -f run_voice

# Margins: every peak the distance filter keeps (prominence >= 0.05 st) and
# the contour's range, so that the count at any (prominence, fraction) can be
# predicted between grid points. runs/ID.mrg: id n_true range prominences(desc)
margin_voice() {
  local id=$1 n=$2 out range proms
  cd "$VOICES"
  out=$("$INTOMO" segment "$id.wav" --json --min-prominence 0.001 --min-prominence-fraction 1 \
        --min-distance "$DEFAULT_DIST" --min-segment "$DEFAULT_SEG" 2>/dev/null) || out=""
  range=$(printf '%s\n' "$out" | awk -F'[:,]' '/"threshold"/ { gsub(/[ \t]/, "", $2); print $2 }')
  out=$("$INTOMO" segment "$id.wav" --json --min-prominence 0.05 --min-prominence-fraction 0.001 \
        --min-distance "$DEFAULT_DIST" --min-segment "$DEFAULT_SEG" 2>/dev/null) || out=""
  proms=$(printf '%s\n' "$out" | awk '/"prominence"/ { s = $0; sub(/.*"prominence":[ \t]*/, "", s); sub(/[^-0-9.eE+].*/, "", s); print s }' |
          sort -gr | paste -sd, -)
  printf '%s\t%s\t%s\t%s\n' "$id" "$n" "${range:-0}" "${proms:--}" >"$RUNS/$id.mrg"
}
export -f margin_voice
export DEFAULT_DIST

run_all() { # $1: configs file
  local cfgs=$1
  export cfgs
  rm -f "$RUNS"/*.tsv
  cut -f1 "$VOICES/manifest.tsv" | xargs -P "$JOBS" -I{} bash -c \
    'line=$(awk -F"\t" -v id="$1" "\$1 == id" "$VOICES/manifest.tsv"); run_voice "$line" "$cfgs"' _ {}
  cat "$RUNS"/v*.tsv
}

start=$(date +%s)
run_all "$OUT_DIR/configs.tsv" >"$OUT_DIR/results_grid.tsv"

# Score: per config, overall and per group. score.awk reads manifest then results.
cat >"$OUT_DIR/score.awk" <<'AWK'
BEGIN { FS = OFS = "\t" }
FNR == NR { noise[$1] = $2; dis[$1] = $3; glide[$1] = $4; base[$1] = $5; truth[$1] = $9; next }
{
  id = $1; c = $2; n = $3; k = $4
  if (!(c in seen)) { seen[c] = 1; order[++nc] = c }
  low = (base[id] < 130) ? "low" : "high"
  ng = "n_" noise[id]; dg = "d_" dis[id]; gg = (glide[id] ? "g_glide" : "g_flat"); bg = "b_" low
  err = k - n; ae = err < 0 ? -err : err
  split("all " ng " " dg " " gg " " bg, groups, " ")
  for (g in groups) {
    G = groups[g]; tot[c, G]++; abserr[c, G] += ae
    if (err > 0) over[c, G]++
    if (err < 0) under[c, G]++
    if (err == 0) {
      ok[c, G]++
      nt = split(truth[id], tt, ","); split($5, pt, ",")
      for (i = 1; i <= nt; i++) { d = pt[i] - tt[i]; dt[c, G] += (d < 0 ? -d : d); ndt[c, G]++ }
    }
  }
}
END {
  for (i = 1; i <= nc; i++) {
    c = order[i]
    split(c, parts, "_"); p = substr(parts[1], 2); f = substr(parts[2], 2); d = substr(parts[3], 2)
    line = c OFS p OFS f OFS d
    split("all n_clean n_20 n_10 d_none d_ripple d_vibrato g_flat g_glide b_low b_high", GL, " ")
    for (j = 1; j in GL; j++) {
      g = GL[j]; t = tot[c, g] + 0
      acc = t ? 100 * ok[c, g] / t : 0
      mae = t ? abserr[c, g] / t : 0
      mdt = ndt[c, g] ? 1000 * dt[c, g] / ndt[c, g] : -1
      line = line OFS sprintf("%.1f", acc) OFS sprintf("%.2f", mae) OFS sprintf("%.1f", mdt) OFS (over[c, g] + 0) OFS (under[c, g] + 0) OFS t
    }
    print line
  }
}
AWK
# scores columns: label p f d, then per group (11 groups) acc mae dt over under n
awk -f "$OUT_DIR/score.awk" "$VOICES/manifest.tsv" "$OUT_DIR/results_grid.tsv" >"$OUT_DIR/scores_grid.tsv"

# Best (prom, frac): max accuracy, then min mean |error|, then min timing error,
# then the larger prominence and fraction (more robust to unseen distractors).
best=$(sort -t$'\t' -k5,5gr -k6,6g -k7,7g -k2,2gr -k3,3gr "$OUT_DIR/scores_grid.tsv" | head -1)
best_p=$(cut -f2 <<<"$best")
best_f=$(cut -f3 <<<"$best")
best_fp=$best_f; [[ $best_f == 0 ]] && best_fp=0.001
for d in $DISTS; do
  printf 'p%s_f%s_d%s\t%s\t%s\t%s\n' "$best_p" "$best_f" "$d" "$best_p" "$best_fp" "$d"
done >"$OUT_DIR/configs_dist.tsv"
# the current defaults with the other distances, for comparison
for d in $DISTS; do
  [[ "$best_p/$best_f" == "1/0.15" ]] && break
  printf 'p1_f0.15_d%s\t1\t0.15\t%s\n' "$d" "$d"
done >>"$OUT_DIR/configs_dist.tsv"
run_all "$OUT_DIR/configs_dist.tsv" >"$OUT_DIR/results_dist.tsv"
awk -f "$OUT_DIR/score.awk" "$VOICES/manifest.tsv" "$OUT_DIR/results_dist.tsv" >"$OUT_DIR/scores_dist.tsv"
cat "$RUNS"/v*.trk >"$OUT_DIR/tracker.tsv"
cut -f1,8 "$VOICES/manifest.tsv" | xargs -P "$JOBS" -n 2 bash -c 'margin_voice "$1" "$2"' _
cat "$RUNS"/v*.mrg >"$OUT_DIR/margins.tsv"
cat "$OUT_DIR/results_grid.tsv" "$OUT_DIR/results_dist.tsv" >"$OUT_DIR/results.tsv"
elapsed=$(( $(date +%s) - start ))

# ------------------------------------------------------------------- report
report() {
  local nvoices
  nvoices=$(wc -l <"$VOICES/manifest.tsv")
  echo "# Segmenter thresholds: accent-count accuracy"
  echo
  echo "$nvoices synthetic voices (seed $SEED): 3 noise levels x 3 distractor groups x 10,"
  echo "1-5 accents of 2-8 st, 0.12-0.35 s wide; baselines 90-300 Hz; half on a declining glide."
  echo "min-segment $DEFAULT_SEG s throughout. Fraction 0 was passed as 0.001. Wall time ${elapsed} s, $JOBS jobs."
  echo
  echo "acc = exact-count accuracy (%), |err| = mean |peaks - accents|, dt = mean |peak time - accent time|"
  echo "(ms, exact-count voices only), over/under = voices with too many / too few peaks."
  echo
  echo "## Grid: min-prominence x fraction (min-distance $DEFAULT_DIST s)"
  echo
  echo "| min-prom st | fraction | acc % | \|err\| | dt ms | over | under | clean | 20 dB | 10 dB | none | ripple | vibrato |"
  echo "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  # group offsets: all=5.., each group 6 columns; acc of group g at 5+6*g
  awk -F'\t' '{ m = ($2 == 1 && $3 == 0.15) ? "**" : ""
    printf "| %s%s%s | %s%s%s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n",
      m, $2, m, m, $3, m, $5, $6, $7, $8, $9, $11, $17, $23, $29, $35, $41 }' "$OUT_DIR/scores_grid.tsv"
  echo
  echo "Bold: the current defaults. Per-group columns are exact-count accuracy (%)."
  echo
  echo "Best (prominence, fraction) by accuracy, then |err|, then dt, then the larger thresholds:"
  echo "min-prominence $best_p, fraction $best_f. Configurations tied with it on accuracy:"
  awk -F'\t' -v a="$(cut -f5 <<<"$best")" '$5 == a { printf "%s(%s, %s)", (n++ ? ", " : ""), $2, $3 } END { print "" }' "$OUT_DIR/scores_grid.tsv"
  echo
  echo "## min-distance at the best pair (and at the current defaults)"
  echo
  echo "| min-prom st | fraction | min-dist s | acc % | \|err\| | dt ms | over | under | clean | 20 dB | 10 dB | none | ripple | vibrato |"
  echo "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  awk -F'\t' '{ printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n",
      $2, $3, $4, $5, $6, $7, $8, $9, $11, $17, $23, $29, $35, $41 }' "$OUT_DIR/scores_dist.tsv"
  echo
  echo "## Other groups at the best pair and at the current defaults (min-distance $DEFAULT_DIST)"
  echo
  echo "| config | flat baseline | declining glide | low voice (< 130 Hz) | higher voice |"
  echo "|---|---:|---:|---:|---:|"
  awk -F'\t' -v b="p${best_p}_f${best_f}_d${DEFAULT_DIST}" '$1 == b || $1 == "p1_f0.15_d0.15" {
      printf "| %s | %s%% (n=%s) | %s%% (n=%s) | %s%% (n=%s) | %s%% (n=%s) |\n", $1, $47, $52, $53, $58, $59, $64, $65, $70 }' "$OUT_DIR/scores_grid.tsv"
  echo
  echo "## F0 tracker against the synthesiser's truth (intomo contour, defaults)"
  echo
  echo "gross = voiced frames with |f0 error| > 20 %; missed = truly voiced frames reported unvoiced."
  echo
  echo "| group | voices | gross % | missed % | voices with gross > 5 % |"
  echo "|---|---:|---:|---:|---:|"
  awk -F'\t' 'NR == FNR { g1[$1] = $2; g2[$1] = $3; lo[$1] = ($5 < 130 ? "low <130 Hz" : "higher >=130 Hz"); next }
    { id = $1; split("all|noise " g1[id] "|" g2[id] "|" lo[id], gs, "|")
      for (i = 1; i in gs; i++) { g = gs[i]; if (!(g in v)) order[++no] = g
        v[g]++; nv[g] += $2; gr[g] += $3; mi[g] += $4; if ($2 && $3 / $2 > 0.05) bad[g]++ } }
    END { no = split("all|noise clean|noise 20|noise 10|none|ripple|vibrato|low <130 Hz|higher >=130 Hz", order, "|")
      for (i = 1; i <= no; i++) { g = order[i]
      printf "| %s | %d | %.1f | %.1f | %d |\n", g, v[g], (nv[g] ? 100 * gr[g] / nv[g] : 0), (nv[g] ? 100 * mi[g] / nv[g] : 0), bad[g] + 0 } }' \
    "$VOICES/manifest.tsv" "$OUT_DIR/tracker.tsv"
  echo
  echo "Truly voiced frames reported unvoiced (%), by the true F0 of the frame:"
  echo
  echo "| true F0 | clean | 20 dB | 10 dB |"
  echo "|---|---:|---:|---:|"
  (cd "$VOICES" && while IFS=$'\t' read -r id noise _; do
     awk -F, -v nz="$noise" 'FNR == 1 { next } NR == FNR { t[sprintf("%.2f", $1)] = $2; next }
       { tf = t[sprintf("%.2f", $1)] + 0; if (tf > 0) print nz, (tf >= 400 ? 400 : int(tf / 50) * 50), ($2 > 0 ? 0 : 1) }' \
       "$id.truth.csv" "$id.contour.csv"
   done <manifest.tsv) |
  awk '{ n[$1, $2]++; m[$1, $2] += $3; b[$2] = 1 }
    END { for (x = 50; x <= 400; x += 50) if (x in b) {
        printf "| %s |", (x == 400 ? ">= 400 Hz" : x "-" x + 50 " Hz")
        split("clean 20 10", z, " ")
        for (k = 1; k <= 3; k++) printf " %s |", (n[z[k], x] ? sprintf("%.1f (%d)", 100 * m[z[k], x] / n[z[k], x], n[z[k], x]) : "-")
        print "" } }'
  echo
  echo "(frame counts in parentheses)"
  echo
  echo "## Voices miscounted at the best pair (min-distance $DEFAULT_DIST)"
  echo
  echo "| voice | noise | distractor | base Hz | accents (st) | found | true times s | found times s | tracker gross % | note |"
  echo "|---|---|---|---:|---|---:|---|---|---:|---|"
  awk -F'\t' -v b="p${best_p}_f${best_f}_d${DEFAULT_DIST}" '
    FILENAME ~ /manifest/ { m[$1] = $0; next }
    FILENAME ~ /tracker/ { tg[$1] = ($2 ? 100 * $3 / $2 : 0); next }
    $2 == b && $4 != $3 { split(m[$1], f, "\t")
      printf "| %s | %s | %s | %s | %s | %d | %s | %s | %.1f | %s |\n", $1, f[2], f[3], f[5], f[10], $4, f[9], $5, tg[$1], f[11] }' \
    "$VOICES/manifest.tsv" "$OUT_DIR/tracker.tsv" "$OUT_DIR/results_grid.tsv"
  echo
  echo "## Margins between grid points (min-distance $DEFAULT_DIST)"
  echo
  echo "From one run per voice that keeps every peak of prominence >= 0.05 st, the count at any"
  echo "threshold T = max(min-prominence, fraction x range) is the number of peaks with prominence >= T"
  echo "(min-segment ignored). Check against the measured grid:"
  awk -F'\t' 'NR == FNR { R[$1] = $3; np[$1] = split($4, P, ","); for (i = 1; i <= np[$1]; i++) pr[$1, i] = P[i] + 0; next }
    $2 ~ /_d'"$DEFAULT_DIST"'$/ { split($2, q, "_"); p = substr(q[1], 2) + 0; f = substr(q[2], 2) + 0; if (f == 0) f = 0.001
      T = p > f * R[$1] ? p : f * R[$1]; c = 0; for (i = 1; i <= np[$1]; i++) if (pr[$1, i] >= T) c++
      tot++; if (c != $4) bad++ }
    END { printf "%d of %d (voice, grid point) counts predicted exactly.\n", tot - bad, tot }' \
    "$OUT_DIR/margins.tsv" "$OUT_DIR/results_grid.tsv"
  echo
  echo "Predicted exact-count accuracy (%) on a finer grid:"
  echo
  awk -F'\t' -v fr="0 0.1 0.125 0.15 0.175 0.2 0.225 0.25" '
    { id[++nv] = $1; n[nv] = $2; R[nv] = $3; np[nv] = split($4, P, ","); for (i = 1; i <= np[nv]; i++) pr[nv, i] = ($4 == "-" ? 0 : P[i] + 0)
      if ($4 == "-") np[nv] = 0 }
    END {
      nf = split(fr, F, " ")
      h = "| min-prom st |"; u = "|---:|"
      for (j = 1; j <= nf; j++) { h = h " f " F[j] " |"; u = u "---:|" }
      print h; print u
      for (p = 0.5; p <= 2.001; p += 0.1) {
        line = sprintf("| %.1f |", p)
        for (j = 1; j <= nf; j++) {
          ok = 0
          for (v = 1; v <= nv; v++) { T = p > F[j] * R[v] ? p : F[j] * R[v]; c = 0
            for (i = 1; i <= np[v]; i++) if (pr[v, i] >= T) c++
            if (c == n[v]) ok++ }
          line = line sprintf(" %.1f |", 100 * ok / nv)
        }
        print line
      }
      # per voice: the n-th prominence (weakest accent when the count is right) and the
      # (n+1)-th (strongest extra peak); quantiles over the voices
      for (v = 1; v <= nv; v++) {
        A[v] = (np[v] >= n[v]) ? pr[v, n[v]] : 0; S[v] = (np[v] > n[v]) ? pr[v, n[v] + 1] : 0
        AF[v] = R[v] > 0 ? A[v] / R[v] : 0; SF[v] = R[v] > 0 ? S[v] / R[v] : 0
      }
      print ""
      print "Per voice, the n-th largest prominence (n = true accents; the weakest accent when the count"
      print "is right) and the (n+1)-th (the strongest extra peak), over the " nv " voices:"
      print ""
      print "| quantity | min | 10 % | median | 90 % | max |"
      print "|---|---:|---:|---:|---:|---:|"
      q("n-th prominence, st", A, nv); q("n-th prominence / range", AF, nv)
      q("(n+1)-th prominence, st", S, nv); q("(n+1)-th prominence / range", SF, nv)
    }
    function q(name, X, m,   i, j, t, Y) {
      for (i = 1; i <= m; i++) Y[i] = X[i]
      for (i = 2; i <= m; i++) { t = Y[i]; for (j = i - 1; j >= 1 && Y[j] > t; j--) Y[j + 1] = Y[j]; Y[j + 1] = t }
      printf "| %s | %.2f | %.2f | %.2f | %.2f | %.2f |\n", name, Y[1], Y[1 + int(0.1 * (m - 1) + 0.5)], Y[1 + int(0.5 * (m - 1) + 0.5)], Y[1 + int(0.9 * (m - 1) + 0.5)], Y[m]
    }' "$OUT_DIR/margins.tsv"
  echo
  echo "Raw data: $OUT_DIR (voices/manifest.tsv, results.tsv, scores_*.tsv, tracker.tsv, margins.tsv)."
}
report | tee "$OUT_DIR/segment_thresholds.md"
