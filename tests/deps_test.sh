#!/usr/bin/env bash
# A new machine gets what the tests use: the packages `scripts/install-deps
# check` names, installed on an empty package database without
# recommendations (simulated: apt-get -s with an empty dpkg status), must
# hold every program the tests run and every Python module Blender's scripts
# import.
#
#   - programs: the ones named below, which every run checks, and each one
#     the test run started (the exec log that tests/exec_log.c writes during
#     `ctest`; this test runs after all the others). Each is found on disk,
#     its package found with `dpkg -S` on its resolved path;
#   - Python modules: every module Blender has loaded after importing a clip
#     with its glTF importer and importing numpy and the modules the tests'
#     and the add-on's Blender scripts import; and the modules the tests' own
#     python3 scripts import.
#
# A program or module whose package is neither in the simulated installation
# nor part of every Debian system (Essential, or Priority required) fails the
# test, named with its package.
#
# usage: deps_test.sh CLI SOURCE_DIR BUILD_DIR [EXEC_LOG]
set -uo pipefail
cli=$1 src=$2 build=$3 exec_log=${4:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fails=0
bad() { echo "deps: FAIL: $*" >&2; fails=$((fails + 1)); }

# The programs the tests run by name (each must be checked even when the
# exec log is missing, as when this test runs alone).
programs=(bash node npm chromium blender praat sox espeak-ng tmux python3 valgrind
  cmp diff awk timeout mkfifo sha256sum gzip)

# --- what a new machine would get ----------------------------------------------------------
mapfile -t wanted < <(bash "$src/scripts/install-deps" --list check)
[ "${#wanted[@]}" -gt 0 ] || { echo "deps: FAIL: install-deps --list check printed nothing" >&2; exit 1; }
: > "$work/status"
if ! apt-get install -s --no-install-recommends -o Dir::State::status="$work/status" \
    "${wanted[@]}" > "$work/sim.txt" 2> "$work/sim.err"; then
  echo "deps: FAIL: apt-get cannot simulate installing the check set on an empty machine:" >&2
  grep -E '^E:' "$work/sim.err" >&2 || cat "$work/sim.err" >&2
  exit 1
fi
awk '$1 == "Inst" { print $2 }' "$work/sim.txt" | sort -u > "$work/new-machine.txt"
echo "deps: the check set (${#wanted[@]} packages) installs $(wc -l < "$work/new-machine.txt") packages on an empty machine"

# Part of every Debian system: Essential, or Priority required.
dpkg-query -W -f='${Package} ${Essential} ${Priority}\n' \
  | awk '$2 == "yes" || $3 == "required" { print $1 }' | sort -u > "$work/base.txt"

# on_new_machine PACKAGE: 0 when a new machine has it after install-deps check.
on_new_machine() {
  local p=${1%%:*}
  grep -qxF "$p" "$work/new-machine.txt" || grep -qxF "$p" "$work/base.txt"
}

# package_of PATH: the Debian package that owns PATH (or its resolved path,
# or its /usr-merged twin), empty when none does.
package_of() {
  local path=$1 candidate out
  for candidate in "$path" "$(readlink -f "$path")" "${path/#\/usr\//\/}" "/usr$path"; do
    out=$(dpkg -S "$candidate" 2>/dev/null | grep -v '^diversion by' | head -1) || true
    [ -n "$out" ] && { echo "${out%%:*}" | cut -d, -f1; return; }
  done
}

# --- programs --------------------------------------------------------------------------------
# The drivers: the programs that run the tests' own commands (shells, node,
# python3, CTest, ...). A program that one of them starts is a program the
# tests run; a program started inside another one (Chromium running a helper
# of its own, groff running troff) is that program's business, which its
# package declares. The nearest caller that is not a shell decides (a shell
# script that Chromium runs is Chromium's).
drivers='^(bash|sh|dash|node|nodejs|python3(\.[0-9]+)?|ctest|cmake|make|timeout|env|xargs|setpriv|nice|stdbuf|tmux|valgrind|memcheck-[a-z0-9_-]+)$'
: > "$work/paths.txt"
for p in "${programs[@]}"; do
  where=$(command -v "$p") || { bad "the tests run $p, and it is not installed here"; continue; }
  echo "$where" >> "$work/paths.txt"
done
logged=0
if [ -n "$exec_log" ] && [ -s "$exec_log" ]; then
  sort -u "$exec_log" | while IFS=$'\t' read -r callers path; do
    # The nearest caller that is not a shell decides.
    IFS='|' read -ra chain <<< "$callers"
    decider=
    for exe in "${chain[@]}"; do
      decider=$(basename "$exe")
      [[ $decider =~ ^(sh|dash|bash)$ ]] || break
    done
    [[ $decider =~ $drivers ]] && echo "$path"
  done | sort -u > "$work/logged.txt"
  logged=$(wc -l < "$work/logged.txt")
  cat "$work/logged.txt" >> "$work/paths.txt"
fi
echo "deps: programs: ${#programs[@]} named here, $logged started by this test run (exec log)"
checked=0
while IFS= read -r path; do
  case "$path" in /proc/*) continue ;; esac # a program re-running itself
  [ -x "$path" ] || continue # a PATH lookup that found nothing: the call failed, nothing used
  real=$(readlink -f "$path")
  case "$real" in
    "$(readlink -f "$src")"/* | "$(readlink -f "$build")"/* | /tmp/*) continue ;;
  esac
  pkg=$(package_of "$path")
  if [ -z "$pkg" ]; then
    bad "the tests run $path ($real), which no Debian package installs: a new machine has no such program"
    continue
  fi
  on_new_machine "$pkg" || bad "the tests run $path from $pkg, which scripts/install-deps check does not install on a new machine"
  checked=$((checked + 1))
done < <(sort -u "$work/paths.txt")
echo "deps: $checked program paths checked"

# --- Python modules ---------------------------------------------------------------------------
# module_packages FILE_LIST: the package of every module file listed, checked.
check_modules() {
  local who=$1 list=$2 file pkg n=0
  while IFS= read -r file; do
    case "$file" in /*) ;; *) continue ;; esac # <stdin>, <frozen ...>: no file
    case "$file" in "$(readlink -f "$src")"/* | /tmp/*) continue ;; esac
    pkg=$(package_of "$file")
    if [ -z "$pkg" ]; then
      bad "$who loads $file, which no Debian package installs"
      continue
    fi
    echo "$pkg"
  done < "$list" | sort | uniq -c | while read -r count pkg; do
    on_new_machine "$pkg" || echo "deps: FAIL: $who loads $count module files from $pkg, which scripts/install-deps check does not install on a new machine" >&2
  done
}

# The top-level imports of some Python sources, one module name a line.
imports_of() {
  sed -nE 's/^(import|from)[[:space:]]+([A-Za-z_][A-Za-z0-9_]*).*/\2/p' "$@" 2>/dev/null | sort -u
}

# Blender: import a clip with the glTF importer, import numpy and what the
# Blender scripts import, then list every module file loaded.
"$cli" fit "$src/samples/one-accent.wav" -o "$work/clip.glb" -q 2> "$work/fit.err" \
  || { cat "$work/fit.err" >&2; bad "intomo fit failed: no clip for Blender to import"; }
mapfile -t blender_scripts < <(ls "$src"/tests/blender*.py "$src"/scripts/blender_gltf.py "$src"/blender/*/*.py 2>/dev/null)
imports_of "${blender_scripts[@]}" > "$work/blender-imports.txt"
cat > "$work/modules.py" <<'PY'
import importlib, sys
out, clip, names, scripts = sys.argv[sys.argv.index("--") + 1:]
sys.path.insert(0, scripts)  # the Blender scripts' shared module, scripts/blender_gltf.py
# What Blender loads by itself at start (site's .pth files of whatever is
# installed here) is not what importing a clip needs.
at_start = set(sys.modules)
import bpy
import numpy  # Blender's glTF importer needs it
# Debian's Blender 3.4.1 importer calls np.bool, gone from numpy 1.24
# (tests/blender_check.py and the add-on do the same).
if numpy.__dict__.get("bool") is not bool:
    numpy.bool = bool
result = bpy.ops.import_scene.gltf(filepath=clip)
if result != {"FINISHED"}:
    sys.exit(4)
for name in open(names).read().split():
    try:
        importlib.import_module(name)
    except ImportError as e:
        # A module of the project's own (the add-on's package) is not on the path.
        if name not in ("intomo_blender",):
            print("deps: cannot import", name, ":", e, file=sys.stderr)
            sys.exit(3)
with open(out, "w") as f:
    f.write(numpy.__file__ + "\n")
    for key, m in list(sys.modules.items()):
        path = getattr(m, "__file__", None)
        if key not in at_start and path:
            f.write(path + "\n")
PY
if command -v blender > /dev/null; then
  if blender -b --factory-startup --python-exit-code 1 --python "$work/modules.py" -- \
      "$work/blender-modules.txt" "$work/clip.glb" "$work/blender-imports.txt" "$src/scripts" \
      > "$work/blender.log" 2>&1; then
    sort -u "$work/blender-modules.txt" -o "$work/blender-modules.txt"
    echo "deps: Blender loaded $(wc -l < "$work/blender-modules.txt") module files"
    check_modules "Blender" "$work/blender-modules.txt" 2>&1 | tee -a "$work/module-fails.txt" >&2
  else
    grep -E "Error|error" "$work/blender.log" | head -5 >&2
    bad "Blender could not import a clip and numpy (see above)"
  fi
fi

# The tests' own python3 scripts (not Blender's).
mapfile -t py_scripts < <(ls "$src"/tests/*.py 2>/dev/null | grep -v '/blender')
if [ "${#py_scripts[@]}" -gt 0 ]; then
  imports_of "${py_scripts[@]}" > "$work/py-imports.txt"
  if /usr/bin/python3 - "$work/py-modules.txt" "$work/py-imports.txt" <<'PY'
import importlib, sys
out, names = sys.argv[1:]
# What python3 loads by itself at start (site's .pth files of whatever is
# installed) is not what the tests import.
at_start = set(sys.modules)
for name in open(names).read().split():
    importlib.import_module(name)
with open(out, "w") as f:
    for key, m in list(sys.modules.items()):
        if key not in at_start and getattr(m, "__file__", None):
            f.write(m.__file__ + "\n")
PY
  then
    sort -u "$work/py-modules.txt" -o "$work/py-modules.txt"
    check_modules "python3" "$work/py-modules.txt" 2>&1 | tee -a "$work/module-fails.txt" >&2
  else
    bad "python3 cannot import what the tests' scripts import"
  fi
fi
if [ -s "$work/module-fails.txt" ]; then
  fails=$((fails + $(grep -c FAIL "$work/module-fails.txt")))
fi

if [ "$fails" -ne 0 ]; then
  echo "deps: $fails problem(s): add the packages named above to scripts/install-deps" >&2
  exit 1
fi
echo "deps: OK: a new machine gets every program and module the tests use"
