#!/usr/bin/env python3
"""Two or more intomo builds timed in alternation, for a change too small for
separate bench runs to show: on a shared machine the time of a whole run
drifts by more than such a change between one hyperfine run and the next.

    python3 bench/alternate.py RUNS VOICE.wav INTOMO_A INTOMO_B [INTOMO_C ...]

Each round runs `INTOMO fit VOICE -o OUT.glb --csv OUT.csv` (the issue-22
job, in a folder of its own, outputs replaced as in a bench run) once with
every build in turn, A B C A B C ...; three rounds warm up and are not
counted, then RUNS rounds are. For each build: the median and mean wall time
of its runs (from before the process is made to after it is reaped, so a
little above hyperfine's), and the median over rounds of its run's time over
A's in the same round: below 1, faster than A. VOICE: a bench run's
OUT/voice10s.wav (bench/pipeline.sh), or any voice.
"""
import os
import statistics
import subprocess
import sys
import tempfile
import time

WARM_UP_ROUNDS = 3


def main(argv):
    if len(argv) < 5:
        sys.stderr.write(__doc__)
        return 2
    try:
        runs = int(argv[1])
    except ValueError:
        runs = 0
    if runs < 1:
        sys.stderr.write("alternate.py: RUNS must be a whole number of at least 1\n")
        return 2
    voice, builds = argv[2], argv[3:]
    if not os.path.isfile(voice):
        sys.stderr.write(f"alternate.py: {voice}: no such file\n")
        return 2
    for build in builds:
        if not os.access(build, os.X_OK):
            sys.stderr.write(f"alternate.py: {build}: not an executable intomo\n")
            return 2
    times = {build: [] for build in builds}
    with tempfile.TemporaryDirectory() as work, open(os.devnull, "wb") as null:
        clip, csv = os.path.join(work, "out.glb"), os.path.join(work, "out.csv")
        for round_index in range(WARM_UP_ROUNDS + runs):
            for build in builds:
                started = time.perf_counter()
                done = subprocess.run([build, "fit", voice, "-o", clip, "--csv", csv],
                                      stdout=null, stderr=null)
                took_ms = (time.perf_counter() - started) * 1e3
                if done.returncode != 0:
                    sys.stderr.write(f"alternate.py: {build} fit {voice} failed "
                                     f"(exit {done.returncode})\n")
                    return 1
                if round_index >= WARM_UP_ROUNDS:
                    times[build].append(took_ms)
    first = times[builds[0]]
    print(f"| build | median (ms) | mean (ms) | median of the rounds' ratios to {builds[0]} |")
    print("|---|---:|---:|---:|")
    for build in builds:
        ratios = [t / a for t, a in zip(times[build], first)]
        print(f"| {build} | {statistics.median(times[build]):.2f} | "
              f"{statistics.mean(times[build]):.2f} | {statistics.median(ratios):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
