#!/usr/bin/env bash
# The real-voice benchmark as a test: intomo's F0 against Praat and the fitted
# hand speed against Praat's pitch on real recorded voices from Debian packages
# (bench/realvoices/; scripts/install-deps installs praat and the voices).
# One check per target of bench/realvoices/score.py; fails when any fails.
#
# usage: tests/real_voices_test.sh INTOMO SOURCE_DIR BUILD_DIR
set -euo pipefail
if [[ $# -ne 3 ]]; then
  echo "usage: $0 INTOMO SOURCE_DIR BUILD_DIR" >&2
  exit 2
fi
intomo=$1 src=$2 build=$3
mkdir -p "$build/tests"
out=$(mktemp -d "$build/tests/real_voices.XXXXXX")

status=0
bash "$src/bench/realvoices/run.sh" "$intomo" "$out" >"$out/bench.out" 2>"$out/bench.err" || status=$?
cat "$out/bench.out"
# 0: all targets pass; 3: some fail. Anything else is an error of the bench.
if [[ $status -ne 0 && $status -ne 3 ]]; then
  cat "$out/bench.err" >&2
  echo "real_voices: the bench failed (exit $status); outputs in $out" >&2
  echo "real_voices: 0 passed, 1 failed"
  exit 1
fi
passed=$(grep -c '^target [a-z_0-9]*: pass$' "$out/bench.out" || true)
failed=$(grep -c '^target [a-z_0-9]*: FAIL$' "$out/bench.out" || true)
if [[ $((passed + failed)) -eq 0 ]]; then
  echo "real_voices: the bench printed no target lines; outputs in $out" >&2
  echo "real_voices: 0 passed, 1 failed"
  exit 1
fi
[[ -s $out/bench.err ]] && { echo "--- bench notes:"; cat "$out/bench.err"; }
echo "outputs in $out"
echo "real_voices: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
