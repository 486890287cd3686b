#!/usr/bin/env bash
# The README and the docs tell the truth: every `build/intomo` command they show
# runs as shown, the README's worked example prints what the README says it
# prints, and docs/cli.md holds the current `intomo --help`.
# usage: readme_test.sh INTOMO SOURCE_DIR BUILD_DIR
set -u
. "$(dirname "$0")/lib.sh"
cli_test_begin readme "" "$@"
make_work "$build"

# A directory that looks like a checkout to the commands: build/intomo is the
# program under test, samples/ the samples, take.wav (the guide's recording) a
# copy of a sample.
mkdir -p "$work/build"
ln -s "$(readlink -f "$cli")" "$work/build/intomo"
ln -s "$src/samples" "$work/samples"
ln -s "$src/tests" "$work/tests"
cp "$src/samples/two-accents.wav" "$work/take.wav"
# The microphone of the `intomo record` examples: ALSA's file plugin plays a
# sample as the default input and as a "USB" one, in a HOME of the test's own.
export HOME=$work/home
mkdir -p "$HOME"
sox "$src/samples/two-accents.wav" -r 44100 -b 16 -e signed -c 1 -t raw "$work/mic.raw" pad 0.3 2
cat >"$HOME/.asoundrc" <<EOF
pcm.!default { type file; slave.pcm "null"; file "/dev/null"; infile "$work/mic.raw"; format "raw"; }
pcm.USB_microphone { type file; slave.pcm "null"; file "/dev/null"; infile "$work/mic.raw"; format "raw"; }
EOF

# 1. docs/cli.md quotes the help word for word.
awk '/^```$/ { if (inside) exit; inside = 1; next } inside' "$src/docs/cli.md" > "$work/help.md"
"$cli" --help > "$work/help.txt"
if diff -u "$work/help.md" "$work/help.txt" > "$work/help.diff"; then ok
else bad "docs/cli.md does not quote 'intomo --help':"; cat "$work/help.diff" >&2; fi

# 1b. The man page documents every option --help lists.
for option in $(grep -oE -- "--[a-z][a-z0-9-]*" "$work/help.txt" | sort -u); do
  if grep -qF -- "$(printf '%s' "$option" | sed 's/-/\\-/g')" "$src/docs/intomo.1"; then ok
  else bad "docs/intomo.1 does not document $option"; fi
done

# 1c. The man page's OPTIONS section is what the option table makes
#     (intomo-cli-docs, beside the program: scripts/update-cli-docs remakes it).
docs_tool=$(dirname "$(readlink -f "$cli")")/intomo-cli-docs
if [ -x "$docs_tool" ]; then
  "$docs_tool" man > "$work/options.roff"
  awk '/^\.SH OPTIONS/ { inside = 1 } inside && /^\.SH / && !/^\.SH OPTIONS/ { exit } inside' \
    "$src/docs/intomo.1" > "$work/options.man"
  if diff -u "$work/options.man" "$work/options.roff" > "$work/options.diff"; then ok
  else bad "docs/intomo.1's OPTIONS is not what the option table makes (scripts/update-cli-docs):"
       cat "$work/options.diff" >&2; fi
else bad "$docs_tool is missing (build the intomo_cli_docs target)"; fi

# 1d. The parser takes every option the man page names: none is "unknown".
awk '/^\.SH OPTIONS/ { inside = 1; next } inside && /^\.SH / { exit } inside' "$src/docs/intomo.1" \
  > "$work/options.section"
for option in $(grep -oE -- '\\-\\-[a-z]([a-z0-9]|\\-)*' "$work/options.section" |
                sed 's/\\//g' | sort -u); do
  "$cli" fit "$option" > /dev/null 2> "$work/option.err" < /dev/null
  if grep -q "unknown option" "$work/option.err"; then bad "the man page names $option; the parser does not know it"
  else ok; fi
done

# 2. The README's console blocks: each "$ build/intomo ..." line, run, prints
#    the lines under it.
awk -v dir="$work/console" '
  /^```console/ { inside = 1; next }
  /^```/ { inside = 0; next }
  inside && /^\$ / { n++; file = sprintf("%s.%02d", dir, n); print substr($0, 3) > (file ".cmd"); printf "" > (file ".out"); next }
  inside && n { print >> (file ".out") }' "$src/README.md"
shopt -s nullglob
commands=("$work"/console.*.cmd)
[ "${#commands[@]}" -gt 0 ] && ok || bad "README.md has no console example"
for cmd in "${commands[@]}"; do
  line=$(cat "$cmd")
  case $line in build/intomo*) ;; *) continue ;; esac
  if (cd "$work" && bash -c "$line") > "$work/actual" 2>&1; then ok
  else bad "README: '$line' failed: $(cat "$work/actual")"; continue; fi
  if diff -u "${cmd%.cmd}.out" "$work/actual" > "$work/diff"; then ok
  else bad "README: '$line' prints something else:"; cat "$work/diff" >&2; fi
done

# 3. Every build/intomo command in a sh block of the README and docs/*.md runs.
for doc in "$src/README.md" "$src"/docs/*.md; do
  # (a command continued with a backslash is joined to its next lines)
  awk '/^```sh/ { inside = 1; next } /^```/ { inside = 0; next }
       inside && (more || /^build\/intomo /) {
         command = more ? command " " $0 : $0
         if (command ~ /\\$/) { sub(/\\$/, "", command); more = 1; next }
         more = 0; sub(/[ \t]+#.*$/, "", command); print command }' "$doc" > "$work/sh"
  while IFS= read -r line; do
    if (cd "$work" && bash -c "$line" </dev/null) > "$work/actual" 2>&1; then ok
    else bad "$(basename "$doc"): '$line' failed: $(cat "$work/actual")"; fi
  done < "$work/sh"
done

summary
