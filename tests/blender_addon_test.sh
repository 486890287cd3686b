#!/usr/bin/env bash
# The Blender add-on, end to end in headless Blender 3.4: packs it with
# `make blender-addon`, installs the zip into a throw-away Blender user
# directory and runs tests/blender_addon_check.py (the operator on each test
# character against intomo's own CSV, Fit Again, every refusal).
#
# usage: bash tests/blender_addon_test.sh PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR
#
# Everything goes into a fresh directory under BUILD_DIR, removed when all
# passes and kept, for a look, when something fails.
#
# Exit status: 0 pass, 1 some check fails, 2 setup problem (blender missing).
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin blender_addon "" "$@"
need_program blender "Debian package blender; scripts/install-deps"
echo "blender_addon: $(blender --version 2>/dev/null | head -n 1)"
make_work "$build"

# The zip as a user gets it.
if ! make --no-print-directory -s -C "$src" blender-addon BUILD_DIR="$work/pack" \
    >"$work/pack.log" 2>&1; then
  echo "FAIL: make blender-addon failed:"
  sed 's/^/  /' "$work/pack.log"
  exit 1
fi
zip="$work/pack/intomo-blender.zip"
if [ ! -s "$zip" ]; then
  echo "FAIL: make blender-addon did not write $zip"
  exit 1
fi

# A user directory of its own: the add-on is installed there, not into the
# Blender configuration of whoever runs the tests.
mkdir -p "$work/user/scripts" "$work/user/config" "$work/work"
BLENDER_USER_SCRIPTS="$work/user/scripts" BLENDER_USER_CONFIG="$work/user/config" \
  blender -b --factory-startup --python-exit-code 1 \
  --python "$src/tests/blender_addon_check.py" -- \
  "$zip" "$cli" "$src" "$work/work" >"$work/blender.log" 2>&1
status=$?
# Blender's own chatter (its banner, the importer's and exporter's progress)
# is dropped; the check's lines start with "blender_addon:".
grep -e "^blender_addon: " -e Traceback -e "^  File " -e "Error" "$work/blender.log" |
  grep -v "Draco mesh compression"
if [ "$status" -eq 0 ] && grep -q "^blender_addon: [0-9]* checks, 0 failed" "$work/blender.log"; then
  echo "blender_addon: PASS"
  exit 0
fi
echo "blender_addon: FAIL: blender exited with status $status (log: $work/blender.log)"
exit 1
