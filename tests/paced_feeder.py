"""Feeds raw 16-bit mono audio into a FIFO at its own byte rate, over and over.

usage: python3 paced_feeder.py FIFO RAW [RATE_HZ]

The FIFO is the infile of an ALSA file-plugin capture device (record_test.sh):
a take then lasts as long as the voice. A reader that goes away (PortAudio
opening every device when it starts, or a take that ended) is waited for
again, and the feed goes on where it was.
"""
import sys
import time

fifo, raw_path = sys.argv[1], sys.argv[2]
rate_hz = int(sys.argv[3]) if len(sys.argv) > 3 else 44100
raw = open(raw_path, "rb").read()
bytes_per_s = 2.0 * rate_hz
chunk = int(bytes_per_s) // 50  # 20 ms
position = 0
while True:
    try:
        with open(fifo, "wb", buffering=0) as out:
            started, sent = time.monotonic(), 0
            while True:
                block = raw[position:position + chunk]
                out.write(block)
                position = (position + len(block)) % len(raw)
                sent += len(block)
                ahead = sent / bytes_per_s - (time.monotonic() - started)
                if ahead > 0:
                    time.sleep(ahead)
    except OSError:
        time.sleep(0.01)
