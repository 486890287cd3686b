#!/usr/bin/env bash
# The latency of a live take: from the end of a 3 s take to the clip on disk
# (trim, the take's WAV, analysis, segmentation, fit, clip, CSV, report and
# plot written), as `intomo record -v` measures it and prints it ("end of take
# to clip on disk: X ms"). The take comes from ALSA's file plugin, a capture
# device made of raw audio (a temporary HOME's .asoundrc), so no microphone is
# needed; the issue's target is <= 50 ms on this machine.
#
# usage: bash bench/record_latency.sh BUILD_DIR OUT_DIR [RUNS]
set -euo pipefail
build=$(realpath "$1")
out=$(mkdir -p "$2" && realpath "$2")
runs=${3:-15}
intomo=$build/intomo
synth=$build/synth-voice
readonly TARGET_MS=50

export HOME=$out/home
mkdir -p "$HOME"
# 3 s in all: 2.6 s of voice with three accents, 0.2 s of silence each side;
# then 1.5 s of silence, so the take ends at the silence (--stop-silence 1).
"$synth" -o "$out/take3s.wav" --rate 44100 --vowel a --duration 2.6 --pad 0.2 \
  --base-hz 150 --end-hz 130 --accent 0.45:4:0.35 --accent 1.3:5:0.35 --accent 2.15:3.5:0.35
sox "$out/take3s.wav" -b 16 -e signed -c 1 -t raw "$out/take3s.raw" pad 0 1.5
cat >"$HOME/.asoundrc" <<EOF
pcm.take { type file; slave.pcm "null"; file "/dev/null"; infile "$out/take3s.raw"; format "raw"; }
EOF

: >"$out/latency_ms.txt"
for i in $(seq 1 "$runs"); do
  rm -rf "$out/run" && mkdir -p "$out/run"
  "$intomo" record --device take -v -o "$out/run/take.glb" --csv "$out/run/take.csv" \
    --report "$out/run/take.json" --plot "$out/run/take.svg" </dev/null 2>/dev/null |
    awk '/^end of take to clip on disk:/ { print $(NF - 1) }' >>"$out/latency_ms.txt"
done
sort -n "$out/latency_ms.txt" >"$out/latency_sorted.txt"
n=$(wc -l <"$out/latency_sorted.txt")
[ "$n" -eq "$runs" ] || { echo "record_latency: $n of $runs runs printed a latency" >&2; exit 1; }
median=$(awk -v n="$n" 'NR == int((n + 1) / 2) { print }' "$out/latency_sorted.txt")
low=$(head -1 "$out/latency_sorted.txt")
high=$(tail -1 "$out/latency_sorted.txt")
stages=$("$intomo" fit "$out/take3s.wav" -v -o "$out/run/fit.glb" 2>/dev/null | grep '^stages:')

echo "### End of a 3 s take to the clip on disk (\`bash bench/record_latency.sh BUILD OUT $runs\`)"
echo
echo "- machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg) at the end"
echo "- take: $(soxi -D "$out/take3s.wav") s at 44.1 kHz (synth-voice, three accents), from ALSA's file plugin"
echo "- outputs: clip (.glb), take WAV, CSV, report, plot"
echo "- $runs runs: median $median ms, min $low ms, max $high ms"
echo "- one \`intomo fit -v\` of the same file: $stages"
echo
verdict=$(awk -v m="$median" -v t=$TARGET_MS 'BEGIN { print (m <= t) ? "PASS" : "FAIL" }')
echo "| target | measured | verdict |"
echo "|---|---|---|"
echo "| end of a 3 s take to the clip on disk <= $TARGET_MS ms (issue 14) | median $median ms | $verdict |"
