# shellcheck shell=bash
# The bad-input tests' machinery, sourced by bad_input_test.sh,
# bad_character_test.sh, hostile_character_test.sh and hostile_output_test.sh:
# run intomo, expect a one-line refusal naming the input, nothing written.
# It sources tests/lib.sh (ok, bad, summary, the work folder).
#
#   refusal_setup NAME CLI BUILD_DIR [MAKE_BAD_INPUTS]
#       cli=CLI (made absolute), work=a fresh folder BUILD_DIR/NAME.XXXXXX
#       (absolute; lib.sh's make_work: removed when the test passes, kept when
#       it fails; define work_cleanup to undo more first), users=(the user
#       running the test, and nobody when that is root and setpriv can run a
#       command as nobody), out=$work/out (the folder a refusal must leave
#       empty), user= (refuses runs as the user running the test); with
#       MAKE_BAD_INPUTS (tests/make_bad_inputs.c), in=$work/in holding what
#       it makes.
#   run USER ARGS...       $cli ARGS as USER (nobody through setpriv), killed
#                          after $REFUSAL_TIMEOUT_S (60) seconds.
#   as USER COMMAND...     a command as USER.
#   refused WHAT PATTERN [NAMED]
#       judges the last run, whose exit status is in $rc and standard error in
#       $work/stderr: exit 1, exactly one line, starting "intomo: ", matching
#       PATTERN (grep -E), containing NAMED when given, no control byte in it.
#       Returns 1 (after counting the failure) when any of that is not so.
#   refuses WHAT PATTERN NAMED -- ARGS...
#       empties $out, runs intomo ARGS as $user (the user running the test when
#       unset), judges it with refused, and checks that $out is still empty.
#       WHAT is prefixed with "$user: " when $user is set.
#   summary (lib.sh)       prints "NAME: N passed, M failed"; true when none failed.

. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

REFUSAL_TIMEOUT_S=${REFUSAL_TIMEOUT_S:-60}

refusal_setup() {
  test_begin "$1" 0 + ""
  cli=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
  make_work "$3"
  chmod 755 "$work"
  out=$work/out
  mkdir "$out"
  if [ $# -ge 4 ]; then
    in=$work/in
    mkdir "$in"
    "$4" "$in" > /dev/null || { echo "$test_name: make_bad_inputs failed" >&2; exit 1; }
  fi
  user=
  users=("$(id -un)")
  if [ "$(id -u)" -eq 0 ]; then
    if setpriv --reuid=nobody --regid=nogroup --clear-groups true 2>/dev/null; then
      users+=(nobody)
    else
      bad "running as root, but setpriv cannot run a command as nobody"
    fi
  fi
}

run() {
  local who=$1
  shift
  if [ "$who" = nobody ]; then
    timeout "$REFUSAL_TIMEOUT_S" setpriv --reuid=nobody --regid=nogroup --clear-groups "$cli" "$@"
  else
    timeout "$REFUSAL_TIMEOUT_S" "$cli" "$@"
  fi
}

as() {
  local who=$1
  shift
  if [ "$who" = nobody ]; then setpriv --reuid=nobody --regid=nogroup --clear-groups "$@"
  else "$@"; fi
}

# What is wrong with the last run as a refusal ($rc, $work/stderr), or nothing.
refusal_problem() {
  local pattern=$1 named=$2
  local lines; lines=$(wc -l < "$work/stderr")
  local line; line=$(head -n 1 "$work/stderr")
  if [ "$rc" -ne 1 ]; then
    local why=""
    [ "$rc" -ge 124 ] && why=" (timeout, crash or abort)"
    echo "exit $rc, not 1$why: $(head -c 300 "$work/stderr")"
  elif [ "$lines" -ne 1 ]; then
    echo "$lines lines on stderr: $(head -c 300 "$work/stderr")"
  elif [ "${line#intomo: }" = "$line" ]; then
    echo "does not start with 'intomo: ': $line"
  elif [ -n "$named" ] && ! grep -qF -- "$named" "$work/stderr"; then
    echo "does not name $named: $line"
  elif ! grep -qE -- "$pattern" "$work/stderr"; then
    echo "reason not /$pattern/: $line"
  elif LC_ALL=C tr -d '\n' < "$work/stderr" | LC_ALL=C grep -q '[[:cntrl:]]'; then
    echo "a control byte in the message: $(od -c "$work/stderr" | head -3 | tr '\n' ' ')"
  fi
}

refused() {
  local what=$1 problem
  problem=$(refusal_problem "$2" "${3:-}")
  if [ -n "$problem" ]; then bad "$what: $problem"; return 1; fi
  ok
}

refuses() {
  local what=${user:+$user: }$1 pattern=$2 named=$3 problem
  shift 4
  find "$out" -mindepth 1 -delete 2>/dev/null
  run "${user:-$(id -un)}" "$@" > "$work/stdout" 2> "$work/stderr"
  rc=$?
  problem=$(refusal_problem "$pattern" "$named")
  [ -z "$problem" ] && [ -n "$(ls -A "$out")" ] && problem="left $(ls -A "$out" | tr '\n' ' ')"
  if [ -n "$problem" ]; then bad "$what: $problem"; return 1; fi
  ok
}
