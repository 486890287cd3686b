# Sourced by the clip tests (gltf_validator_test.sh, viewer_test.sh).
#
# fit_clip CLI SAMPLE CLIP [FIT OPTIONS...]
#   Runs `CLI fit SAMPLE -o CLIP [FIT OPTIONS...]`, its output in CLIP.log.
#   Returns 0 when it exited 0 and wrote CLIP (and, for a .gltf, the .bin
#   beside it); otherwise prints one "FAIL CLIP: why" line (with the log) and
#   returns 1.
fit_clip() {
  local cli=$1 sample=$2 clip=$3 log="$3.log" status
  shift 3
  "$cli" fit "$sample" -o "$clip" "$@" >"$log" 2>&1
  status=$?
  if [ "$status" -ne 0 ]; then
    echo "FAIL $clip: intomo fit exited with status $status:"
    sed 's/^/  /' "$log"
    return 1
  fi
  if [ ! -s "$clip" ]; then
    echo "FAIL $clip: intomo fit exited 0 but wrote no file"
    return 1
  fi
  if [ "${clip%.gltf}" != "$clip" ] && [ ! -s "${clip%.gltf}.bin" ]; then
    echo "FAIL $clip: no ${clip%.gltf}.bin beside it"
    return 1
  fi
  return 0
}
