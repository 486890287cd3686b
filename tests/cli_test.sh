#!/usr/bin/env bash
# End-to-end tests of the command-line tool: every sample through `fit`,
# standard input, and bad input (exit status, one-line message naming the
# input and the reason, no output left behind).
# usage: cli_test.sh INTOMO SOURCE_DIR BUILD_DIR
set -u
cli=$1 src=$2 build=$3
work=$(mktemp -d "$build/cli-test.XXXXXX")
trap 'rm -rf "$work"' EXIT
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*" >&2; }

# CSV rows: first at the start, last at the target, within 1e-6 m.
check_ends() { # csv sx sy sz tx ty tz
  awk -F, -v sx="$2" -v sy="$3" -v sz="$4" -v tx="$5" -v ty="$6" -v tz="$7" '
    function abs(v) { return v < 0 ? -v : v }
    NR == 1 { if ($0 != "time_s,audio_time_s,x,y,z,vx,vy,vz,speed,target_speed") exit 2; next }
    NR == 2 { if (abs($3-sx) > 1e-6 || abs($4-sy) > 1e-6 || abs($5-sz) > 1e-6 || $1 != 0) exit 3 }
    { last = $0; n = NR }
    END { if (n < 3) exit 4; split(last, f, ",");
          if (abs(f[3]-tx) > 1e-6 || abs(f[4]-ty) > 1e-6 || abs(f[5]-tz) > 1e-6) exit 5 }' "$1"
}

samples=("$src"/samples/*.wav)
[ -e "${samples[0]}" ] || { echo "no samples in $src/samples" >&2; exit 1; }
for wav in "${samples[@]}"; do
  name=$(basename "$wav" .wav)
  if "$cli" fit "$wav" -o "$work/$name.glb" --csv "$work/$name.csv" -q 2>"$work/err"; then ok
  else bad "fit $wav: $(cat "$work/err")"; continue; fi
  [ -s "$work/$name.glb" ] && ok || bad "$name.glb not written"
  if check_ends "$work/$name.csv" -0.2 0.76 0.25 -0.2 0.82 0.55; then ok
  else bad "$name.csv: first row is not the start or last row not the target (awk rc $?)"; fi
done

# Explicit start, target, fps and .gltf output.
wav=${samples[0]}
if "$cli" fit "$wav" -o "$work/x.gltf" --csv "$work/x.csv" --start 0,1,0 --target 0.3,1.1,0.4 \
     --fps 30 -q; then ok; else bad "fit with --start/--target/--fps"; fi
[ -s "$work/x.gltf" ] && [ -s "$work/x.bin" ] && ok || bad "x.gltf + x.bin not written"
check_ends "$work/x.csv" 0 1 0 0.3 1.1 0.4 && ok || bad "x.csv ends"
rows=$(($(wc -l < "$work/x.csv") - 1))
dur=$(tail -n 1 "$work/x.csv" | cut -d, -f1)
expect=$(awk -v d="$dur" 'BEGIN { n = int(d * 30 + 1e-9) + 1; if (d - (n - 1) / 30 >= 1e-4) n++; print n }')
[ "$rows" = "$expect" ] && ok || bad "--fps 30: $rows rows for $dur s, expected $expect"

# Free end: the hand still ends at the target.
"$cli" fit "$wav" -o "$work/f.glb" --csv "$work/f.csv" --free-end -q && ok || bad "--free-end"
check_ends "$work/f.csv" -0.2 0.76 0.25 -0.2 0.82 0.55 && ok || bad "--free-end ends"

# Standard input gives the same motion as the file.
if "$cli" fit - -o "$work/stdin.glb" --csv "$work/stdin.csv" -q < "$wav"; then ok
else bad "fit - < $wav"; fi
"$cli" fit "$wav" -o "$work/file.glb" --csv "$work/file.csv" -q
cmp -s "$work/stdin.csv" "$work/file.csv" && ok || bad "stdin and file CSVs differ"
cmp -s "$work/stdin.glb" "$work/file.glb" || true # the input name differs in extras

# Deterministic: the same input gives byte-identical outputs.
"$cli" fit "$wav" -o "$work/again.glb" --csv "$work/again.csv" -q
"$cli" fit "$wav" -o "$work/again2.glb" --csv "$work/again2.csv" -q
cmp -s "$work/again.csv" "$work/again2.csv" && ok || bad "CSV not deterministic"

# contour: the CSV header and one row per frame.
"$cli" contour "$wav" -o "$work/c.csv" && ok || bad "contour -o"
[ "$(head -n 1 "$work/c.csv")" = "time_s,f0_hz,voiced_prob,loudness_db,feature" ] && ok ||
  bad "contour header: $(head -n 1 "$work/c.csv")"
"$cli" contour "$wav" | cmp -s - "$work/c.csv" && ok || bad "contour to stdout differs"

# Help and version.
"$cli" --help | grep -q "intomo fit INPUT" && ok || bad "--help"
"$cli" fit --help | grep -q -- "--target X,Y,Z" && ok || bad "fit --help"
"$cli" --version | grep -Eq "^intomo [0-9]+\.[0-9]+\.[0-9]+$" && ok || bad "--version"

# Bad input: non-zero exit, one line naming the input and the reason, no output.
expect_error() { # description pattern-in-message input-name-in-message -- args...
  local what=$1 pattern=$2 named=$3
  shift 4
  rm -f "$work"/out.* "$work/out.csv"
  "$cli" "$@" > "$work/stdout" 2> "$work/stderr"
  local rc=$?
  local lines; lines=$(wc -l < "$work/stderr")
  if [ $rc -eq 0 ]; then bad "$what: exit 0"; return; fi
  if [ "$lines" -ne 1 ]; then bad "$what: $lines lines on stderr: $(cat "$work/stderr")"; return; fi
  grep -qF -- "$named" "$work/stderr" || { bad "$what: message does not name $named: $(cat "$work/stderr")"; return; }
  grep -qiE -- "$pattern" "$work/stderr" || { bad "$what: message lacks /$pattern/: $(cat "$work/stderr")"; return; }
  if ls "$work"/out.* > /dev/null 2>&1 || ls "$work"/.out.* > /dev/null 2>&1; then
    bad "$what: left an output file: $(ls -a "$work" | grep out)"; return; fi
  ok
}
printf 'this is not audio\n' > "$work/text.wav"
: > "$work/empty.wav"
mkdir "$work/dir.wav"
expect_error "missing file" "cannot open|no such" "$work/missing.wav" -- fit "$work/missing.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "text file" "not a sound file" "$work/text.wav" -- fit "$work/text.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "empty file" "empty" "$work/empty.wav" -- fit "$work/empty.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "directory" "directory" "$work/dir.wav" -- fit "$work/dir.wav" -o "$work/out.glb" --csv "$work/out.csv"
expect_error "text on stdin" "not a sound file" "standard input" -- fit - -o "$work/out.glb" < "$work/text.wav"
expect_error "bad target" "three numbers" "abc" -- fit "$wav" -o "$work/out.glb" --target abc
expect_error "NaN target" "three numbers" "nan" -- fit "$wav" -o "$work/out.glb" --target nan,0,0
expect_error "target = start" "target is the start" "$wav" -- fit "$wav" -o "$work/out.glb" --start 0,1,0 --target 0,1,0
expect_error "zero duration" "greater than 0" "--duration" -- fit "$wav" -o "$work/out.glb" --duration 0
expect_error "fps 0" "between 1 and 1000" "--fps" -- fit "$wav" -o "$work/out.glb" --fps 0
expect_error "no -o" "no clip named" "$wav" -- fit "$wav"
expect_error "wrong extension" ".glb or .gltf" "$work/out.obj" -- fit "$wav" -o "$work/out.obj"
expect_error "missing output dir" "cannot write" "$work/nodir/out.glb" -- fit "$wav" -o "$work/nodir/out.glb"
cp "$wav" "$work/in.wav"
expect_error "output is the input" "overwrite the input" "$work/in.wav" -- fit "$work/in.wav" -o "$work/out.glb" --csv "$work/in.wav"
cmp -s "$wav" "$work/in.wav" && ok || bad "the input was changed"
expect_error "unknown option" "unknown option" "--bogus" -- fit "$wav" -o "$work/out.glb" --bogus
expect_error "unknown command" "unknown command" "frobnicate" -- frobnicate "$wav"

# A failing run leaves an earlier clip as it was.
"$cli" fit "$wav" -o "$work/keep.glb" -q
cp "$work/keep.glb" "$work/keep.before"
"$cli" fit "$work/text.wav" -o "$work/keep.glb" 2>/dev/null && bad "text input accepted"
cmp -s "$work/keep.glb" "$work/keep.before" && ok || bad "failed run changed an existing clip"
"$cli" fit "$wav" -o "$work/keep.glb" --csv "$work/nodir/x.csv" 2>/dev/null && bad "csv in missing dir accepted"
cmp -s "$work/keep.glb" "$work/keep.before" && ok || bad "a failed CSV write changed the clip"
ls -a "$work" | grep -q '\.intomo-' && bad "temporary files left: $(ls -a "$work" | grep intomo-)" || ok

echo "cli: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
