# Maps a pitch track with its own frame times onto intomo's 10 ms grid.
#
# usage: awk -F, -v frames=N -f bench/pitch/to_grid.awk TRACK.csv > GRID.csv
#
# TRACK.csv: a header, then time_s,f0_hz rows in increasing time (f0 0 where
# unvoiced), e.g. Praat's frames from praat_pitch.praat. Writes N rows
# time_s,f0_hz at i * 10 ms (i = 0 .. N-1). Grid point g takes its voicing
# from the nearest track frame (unvoiced if none lies within 5 ms, i.e. before
# the first or after the last frame); a voiced point takes the F0 interpolated
# geometrically (linearly in log F0, i.e. in cents) between the two track
# frames around it when both are voiced, otherwise the nearest frame's F0.
BEGIN { FS = ","; n = 0; step = 0.01 }
NR > 1 && NF >= 2 { n++; t[n] = $1 + 0; f[n] = $2 + 0 }
END {
  print "time_s,f0_hz"
  k = 1
  for (i = 0; i < frames; i++) {
    g = i * step
    while (k < n && t[k + 1] <= g) k++
    out = 0
    if (n > 0 && g >= t[1] - 0.005 - 1e-9 && g <= t[n] + 0.005 + 1e-9) {
      if (g <= t[1]) near = 1
      else if (k >= n) near = n
      else near = (g - t[k] <= t[k + 1] - g) ? k : k + 1
      if (f[near] > 0) {
        out = f[near]
        if (k < n && g >= t[k] && g <= t[k + 1] && f[k] > 0 && f[k + 1] > 0) {
          w = (g - t[k]) / (t[k + 1] - t[k])
          out = exp((1 - w) * log(f[k]) + w * log(f[k + 1]))
        }
      }
    }
    printf "%.2f,%.4f\n", g, out
  }
}
