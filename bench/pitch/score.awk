# Scores pitch tracks against the synthesised truth (issue 4).
#
# usage: awk -f bench/pitch/score.awk [-v detail=PER_FILE.tsv] \
#            tracker=NAME group=G1 TRUTH1.csv EST1.csv TRUTH2.csv EST2.csv ... \
#            group=G2 TRUTH.csv EST.csv ...
#
# Arguments after the options alternate truth file, estimate file; a
# group=NAME assignment starts a group (its files must follow it together).
# Both files are CSV with a header and time_s,f0_hz first (0 = unvoiced, extra
# columns ignored): the truth from synth-voice --f0-out, the estimate from
# `intomo contour` or to_grid.awk. Frames are matched by index
# round(time_s / 0.01); a truth frame with no estimate row counts unvoiced.
#
# Per group (all frames of its files pooled):
#   gpe      % of frames that both call voiced where |f0/truth - 1| > 0.2
#   fine     median |1200 log2(f0/truth)| (cents) over the other both-voiced frames
#   recall   % of truth-voiced frames called voiced (onset/offset ramps included)
#   fa       % of truth-unvoiced frames called voiced, leaving out the frames
#            within 30 ms (3 frames) of a truth-voiced frame (the ramps' edges)
# and diagnostics: gross errors split into octave up (within 300 cents of
# x2), octave down (of x1/2) and other; the signed median fine error (bias,
# cents, estimate above truth > 0); the 95th percentile of the fine error;
# recall over the core voiced frames (more than 30 ms from any truth-unvoiced
# frame). Prints one tab-separated line per group:
#   tracker group files frames gpe fine recall fa n_both n_gross up down other
#   bias p95 recall_core n_voiced n_unvoiced_scored n_fa
# With -v detail=PATH, appends one line per file to PATH:
#   tracker group file frames n_both n_gross up down other fine bias recall
#   recall_core n_unvoiced_scored n_fa gross_times fa_times
# (the times, in seconds, of the first 12 gross errors / false alarms).
BEGIN { FS = ","; step = 0.01; group = ""; pair = 0 }

# Heap sort of v[1..n] ascending (mawk has no asort).
function sift(v, start, end,    root, child, swap) {
  root = start
  while (2 * root <= end) {
    child = 2 * root
    if (child + 1 <= end && v[child] < v[child + 1]) child++
    if (v[root] < v[child]) {
      swap = v[root]; v[root] = v[child]; v[child] = swap
      root = child
    } else return
  }
}
function heapsort(v, n,    i, swap) {
  for (i = int(n / 2); i >= 1; i--) sift(v, i, n)
  for (i = n; i > 1; i--) {
    swap = v[1]; v[1] = v[i]; v[i] = swap
    sift(v, 1, i - 1)
  }
}
# Quantile q of the sorted v[1..n] (linear between order statistics).
function quantile(v, n, q,    h, lo) {
  if (n == 0) return "nan"
  h = 1 + (n - 1) * q
  lo = int(h)
  if (lo >= n) return v[n]
  return v[lo] + (h - lo) * (v[lo + 1] - v[lo])
}
function pct(a, b) { return b > 0 ? 100.0 * a / b : "nan" }
function log2(x) { return log(x) / log(2) }

function finish_file(    i, j, tv, ev, near_u, near_v, c, ac, nb, ng, nu, nd, no, nv,
                         nvc, nvc_hit, nhit, nus, nfa, gt, ft, ngt, nft, fn, sf, fv, ffv) {
  nb = ng = nu = nd = no = nv = nvc = nvc_hit = nhit = nus = nfa = 0
  gt = ft = ""; ngt = nft = 0; fn = 0
  for (i = 0; i < tn; i++) {
    tv = truth[i] > 0
    ev = (i in est) && est[i] > 0
    if (tv) {
      nv++
      if (ev) nhit++
      near_u = 0
      for (j = i - 3; j <= i + 3; j++) if (j < 0 || j >= tn || truth[j] <= 0) near_u = 1
      if (!near_u) { nvc++; if (ev) nvc_hit++ }
      if (ev) {
        nb++
        c = 1200 * log2(est[i] / truth[i])
        if (est[i] / truth[i] > 1.2 || est[i] / truth[i] < 0.8) {
          ng++
          if (c > 900 && c < 1500) nu++
          else if (c < -900 && c > -1500) nd++
          else no++
          if (ngt < 12) { gt = gt (ngt ? " " : "") sprintf("%.2f", i * step); ngt++ }
        } else {
          ac = c < 0 ? -c : c
          fn++; fv[fn] = ac; sf[fn] = c
          gfine_n++; gfine[gfine_n] = ac; gsigned[gfine_n] = c
        }
      }
    } else {
      near_v = 0
      for (j = i - 3; j <= i + 3; j++) if (j >= 0 && j < tn && truth[j] > 0) near_v = 1
      if (!near_v) {
        nus++
        if (ev) {
          nfa++
          if (nft < 12) { ft = ft (nft ? " " : "") sprintf("%.2f", i * step); nft++ }
        }
      }
    }
  }
  gfiles++; gframes += tn; gboth += nb; ggross += ng; gup += nu; gdown += nd; gother += no
  gvoiced += nv; ghit += nhit; gvcore += nvc; gvcore_hit += nvc_hit; gus += nus; gfa += nfa
  if (detail != "") {
    for (i = 1; i <= fn; i++) ffv[i] = sf[i]
    heapsort(fv, fn); heapsort(ffv, fn)
    printf "%s\t%s\t%s\t%d\t%d\t%d\t%d\t%d\t%d\t%s\t%s\t%s\t%s\t%d\t%d\t%s\t%s\n", \
      tracker, current_group, fname, tn, nb, ng, nu, nd, no, \
      fmt(quantile(fv, fn, 0.5)), fmt(quantile(ffv, fn, 0.5)), fmt(pct(nhit, nv)), \
      fmt(pct(nvc_hit, nvc)), nus, nfa, (gt == "" ? "-" : gt), (ft == "" ? "-" : ft) >> detail
  }
  split("", truth); split("", est)
}
function fmt(x) { return x == "nan" ? "nan" : sprintf("%.2f", x) }

function finish_group(    i) {
  if (gfiles == 0) return
  heapsort(gfine, gfine_n); heapsort(gsigned, gfine_n)
  printf "%s\t%s\t%d\t%d\t%s\t%s\t%s\t%s\t%d\t%d\t%d\t%d\t%d\t%s\t%s\t%s\t%d\t%d\t%d\n", \
    tracker, current_group, gfiles, gframes, fmt(pct(ggross, gboth)), fmt(quantile(gfine, gfine_n, 0.5)), \
    fmt(pct(ghit, gvoiced)), fmt(pct(gfa, gus)), gboth, ggross, gup, gdown, gother, \
    fmt(quantile(gsigned, gfine_n, 0.5)), fmt(quantile(gfine, gfine_n, 0.95)), \
    fmt(pct(gvcore_hit, gvcore)), gvoiced, gus, gfa
  gfiles = gframes = gboth = ggross = gup = gdown = gother = 0
  gvoiced = ghit = gvcore = gvcore_hit = gus = gfa = 0
  gfine_n = 0; split("", gfine); split("", gsigned)
}

FNR == 1 {
  if (pair == 2) finish_file()
  pair = pair == 1 ? 2 : 1
  if (pair == 1) {
    if (group != current_group) { finish_group(); current_group = group }
    tn = 0; fname = FILENAME; sub(/.*\//, "", fname); sub(/\.truth\.csv$/, "", fname)
  }
  next
}
NF >= 2 {
  i = int($1 / step + 0.5)
  if (pair == 1) { truth[i] = $2 + 0; if (i + 1 > tn) tn = i + 1 }
  else est[i] = $2 + 0
}
END {
  if (pair == 2) finish_file()
  else if (pair == 1) { print "score.awk: " FILENAME ": truth without an estimate" > "/dev/stderr"; exit 1 }
  finish_group()
}
