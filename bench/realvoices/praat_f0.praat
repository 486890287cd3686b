# Praat's autocorrelation pitch tracker as the oracle of the real-voice bench.
#
# usage: praat --run bench/realvoices/praat_f0.praat IN.wav OUT.csv
#
# To Pitch (ac) with Praat's own defaults except the time step (10 ms, intomo's
# hop), the floor (60 Hz) and the ceiling (800 Hz), intomo's default range:
#   To Pitch (ac): 0.01, 60, 15, "no", 0.03, 0.45, 0.01, 0.35, 0.14, 800
# Writes Praat's frames as time_s,f0_hz, f0_hz 0 where Praat calls the frame
# unvoiced (Praat centres its frames in the file: the first is not at 0).
form Praat pitch to CSV
  sentence Input_wav
  sentence Output_csv
endform

sound = Read from file: input_wav$
pitch = To Pitch (ac): 0.01, 60, 15, "no", 0.03, 0.45, 0.01, 0.35, 0.14, 800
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
