# shellcheck shell=bash
# The shell tests' shared set-up and counting, sourced by them (and by
# tests/refusal.sh):   . "$(dirname "$0")/lib.sh"
#
#   test_begin NAME MIN MAX ARGS_TEXT "$@"
#       NAME starts the test's messages. Exits 2 with "usage: bash SCRIPT
#       ARGS_TEXT" unless MIN to MAX arguments came (MAX "+": no upper bound).
#       passed=0 failed=0.
#   cli_test_begin NAME OPTIONS_TEXT "$@"
#       test_begin for the arguments PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR
#       and, when OPTIONS_TEXT is not empty, options after them: cli, src
#       and build (absolute), and options=(the options); the CLI must be an
#       executable.
#   ok [TEXT]              counts a passed check (prints "PASS TEXT" when given).
#   bad TEXT               counts a failed check, "FAIL: TEXT" on standard error.
#   summary                prints "NAME: N passed, M failed"; true when none failed.
#   need_executable FILE   exits 2 (a setup problem) unless FILE is executable.
#   need_program PROGRAM HOW
#                          exits 2 unless PROGRAM is on PATH (HOW: how to get it).
#   need_node SOURCE_DIR [PACKAGE...]
#                          exits 2 unless node is on PATH and each npm PACKAGE is
#                          in SOURCE_DIR/tests/node/node_modules.
#   make_work BUILD_DIR    work=a fresh folder BUILD_DIR/NAME.XXXXXX (absolute).
#                          At exit it is removed when the script exits 0, kept
#                          (and named) when it does not; work_cleanup, when
#                          the script defines it, runs first.
#   samples_of SOURCE_DIR  samples=(SOURCE_DIR/samples/*.wav); exits 1 when
#                          there are none.
#   make_variants DIR [make_character_variants.mjs OPTIONS...] (after cli_test_begin)
#                          the test characters' variants into DIR
#                          (tests/node/make_character_variants.mjs, each
#                          validated against its base); false, with its log
#                          printed, when that fails.
#   fit_clip CLI SAMPLE CLIP [FIT OPTIONS...]
#                          runs `CLI fit SAMPLE -o CLIP [FIT OPTIONS...]`, its
#                          output in CLIP.log; true when it exited 0 and wrote
#                          CLIP (and for a .gltf the .bin beside it), else a
#                          failed check (with the log) and false.

test_begin() {
  test_name=$1
  local min=$2 max=$3 usage=$4
  shift 4
  if [ "$#" -lt "$min" ] || { [ "$max" != + ] && [ "$#" -gt "$max" ]; }; then
    echo "usage: bash $0 $usage" >&2
    exit 2
  fi
  passed=0 failed=0
}

cli_test_begin() {
  local name=$1 more=$2 max=3
  shift 2
  [ -z "$more" ] || max=+
  test_begin "$name" 3 "$max" "PATH_TO_intomo_cli SOURCE_DIR BUILD_DIR${more:+ $more}" "$@"
  need_executable "$1"
  cli=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
  src=$(cd "$2" && pwd) || setup_failure "$2: no such folder"
  mkdir -p "$3" && build=$(cd "$3" && pwd) || setup_failure "cannot make $3"
  options=("${@:4}")
}

ok() {
  passed=$((passed + 1))
  [ "$#" -eq 0 ] || echo "PASS $*"
}
bad() {
  failed=$((failed + 1))
  echo "FAIL: $*" >&2
}

summary() {
  echo "$test_name: $passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}

setup_failure() {
  echo "$test_name: setup: $*" >&2
  exit 2
}

need_executable() {
  [ -f "$1" ] && [ -x "$1" ] || setup_failure "$1: no such executable"
}

need_program() {
  command -v "$1" > /dev/null 2>&1 || setup_failure "$1 is not installed ($2)"
}

need_node() {
  local modules=$1/tests/node/node_modules package
  shift
  need_program node "Debian package nodejs; scripts/install-deps"
  for package in "$@"; do
    [ -f "$modules/$package/package.json" ] ||
      setup_failure "$modules/$package is missing; run 'npm ci' in tests/node (or scripts/install-deps)"
  done
}

make_work() {
  mkdir -p "$1" || setup_failure "cannot make $1"
  work=$(cd "$(mktemp -d "$1/$test_name.XXXXXX")" && pwd) ||
    setup_failure "cannot make a work folder in $1"
  trap work_exit EXIT
}

work_exit() {
  local status=$?
  if declare -F work_cleanup > /dev/null; then work_cleanup; fi
  if [ "$status" -eq 0 ]; then
    chmod -R u+rwX "$work" 2> /dev/null
    rm -rf -- "$work"
  else
    echo "$test_name: files kept in $work" >&2
  fi
}

samples_of() {
  shopt -s nullglob
  samples=("$1"/samples/*.wav)
  shopt -u nullglob
  if [ "${#samples[@]}" -eq 0 ]; then
    echo "$test_name: no samples in $1/samples/*.wav" >&2
    exit 1
  fi
}

make_variants() {
  local dir=$1
  shift
  if ! node "$src/tests/node/make_character_variants.mjs" "$dir" "$@" > "$dir.log" 2>&1; then
    sed 's/^/  /' "$dir.log"
    echo "$test_name: the variants are not all valid"
    return 1
  fi
}

fit_clip() {
  local cli=$1 sample=$2 clip=$3 log="$3.log" status
  shift 3
  "$cli" fit "$sample" -o "$clip" "$@" > "$log" 2>&1
  status=$?
  if [ "$status" -ne 0 ]; then
    bad "$clip: intomo fit exited with status $status: $(sed 's/^/  /' "$log")"
  elif [ ! -s "$clip" ]; then
    bad "$clip: intomo fit exited 0 but wrote no file"
  elif [ "${clip%.gltf}" != "$clip" ] && [ ! -s "${clip%.gltf}.bin" ]; then
    bad "$clip: no ${clip%.gltf}.bin beside it"
  else
    return 0
  fi
  return 1
}
