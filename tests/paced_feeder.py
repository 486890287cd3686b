"""Feeds raw 16-bit mono audio into a FIFO at its own byte rate, over and over.

usage: python3 paced_feeder.py FIFO RAW [RATE_HZ [STARTED]]

The FIFO is the infile of an ALSA file-plugin capture device (record_test.sh):
a take then lasts as long as the voice. The FIFO stays open for writing from
the first reader on, so that a reader that opens it later (PortAudio opens
every device when it starts, then the take's stream) always finds a writer
and waits for the audio, instead of reading an end of file; while no one
reads, the feed waits where it was. STARTED, when given, is a file made once
the first reader has the FIFO open: a test waits for it, not for a guess at how
long intomo takes to start.
"""
import os
import time

import sys

fifo, raw_path = sys.argv[1], sys.argv[2]
rate_hz = int(sys.argv[3]) if len(sys.argv) > 3 else 44100
raw = open(raw_path, "rb").read()
bytes_per_s = 2.0 * rate_hz
chunk = int(bytes_per_s) // 50  # 20 ms, less than PIPE_BUF: each write is whole
position = 0
out = os.open(fifo, os.O_WRONLY)  # waits for the first reader
if len(sys.argv) > 4:
    open(sys.argv[4], "w").close()
started, sent = time.monotonic(), 0
while True:
    block = raw[position:position + chunk]
    try:
        os.write(out, block)
    except BrokenPipeError:
        # No reader now: wait for the next, and pace from when it comes.
        time.sleep(0.005)
        started, sent = time.monotonic(), 0
        continue
    position = (position + len(block)) % len(raw)
    sent += len(block)
    ahead = sent / bytes_per_s - (time.monotonic() - started)
    if ahead > 0:
        time.sleep(ahead)
