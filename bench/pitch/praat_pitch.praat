# Praat's autocorrelation pitch tracker as a benchmark oracle (issue 4).
#
# usage: praat --run bench/pitch/praat_pitch.praat IN.wav OUT.csv FLOOR CEILING
#
# Runs To Pitch (ac) with Praat's own defaults except the time step (10 ms,
# intomo's hop) and the floor and ceiling given:
#   To Pitch (ac): 0.01, FLOOR, 15, "no", 0.03, 0.45, 0.01, 0.35, 0.14, CEILING
# (time step, pitch floor, max. candidates, very accurate, silence threshold,
# voicing threshold, octave cost, octave-jump cost, voiced/unvoiced cost,
# pitch ceiling). The analysis window is 3 periods of FLOOR, so a lower floor
# means a longer window.
#
# Writes Praat's own frames: time_s,f0_hz with f0_hz 0 where Praat calls the
# frame unvoiced. Praat centres its frames in the file (the first one is not
# at 0), so they are not on intomo's 10 ms grid; bench/pitch/to_grid.awk maps
# them onto it.
form Praat pitch to CSV
  sentence Input_wav
  sentence Output_csv
  positive Floor_hz 75
  positive Ceiling_hz 600
endform

sound = Read from file: input_wav$
pitch = To Pitch (ac): 0.01, floor_hz, 15, "no", 0.03, 0.45, 0.01, 0.35, 0.14, ceiling_hz
frames = Get number of frames
deleteFile: output_csv$
writeFileLine: output_csv$, "time_s,f0_hz"
for i to frames
  t = Get time from frame number: i
  f = Get value in frame: i, "Hertz"
  if f = undefined
    f = 0
  endif
  appendFileLine: output_csv$, fixed$(t, 6), ",", fixed$(f, 4)
endfor
removeObject: sound, pitch
