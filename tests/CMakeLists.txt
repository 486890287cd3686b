# One test program per module, then end-to-end and viewer tests.
set(INTOMO_UNIT_TESTS status text parallel decode capture take pitch contour segment trajectory fit
  pose export plot report character preview pipeline)
foreach(name IN LISTS INTOMO_UNIT_TESTS)
  add_executable(test_${name} test_${name}.c)
  target_link_libraries(test_${name} PRIVATE intomo intomo_warnings PkgConfig::SNDFILE m)
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND test_${name})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "INTOMO_SOURCE_DIR=${PROJECT_SOURCE_DIR};INTOMO_BUILD_DIR=${PROJECT_BINARY_DIR}")
endforeach()
# The private modules' tests read their headers in src/.
target_include_directories(test_text PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_include_directories(test_pitch PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_include_directories(test_parallel PRIVATE ${PROJECT_SOURCE_DIR}/src)

# intomo_cli_test(NAME SCRIPT [SERIAL] [TIMEOUT SECONDS] [BEFORE ARG...] [AFTER ARG...]):
# the test `bash tests/SCRIPT INTOMO [BEFORE...] SOURCE_DIR BUILD_DIR [AFTER...]`,
# INTOMO the CLI built here; SERIAL: alone on the machine (the browser and
# Blender tests, which time themselves out under load otherwise).
function(intomo_cli_test name script)
  cmake_parse_arguments(T "SERIAL" "TIMEOUT" "BEFORE;AFTER" ${ARGN})
  add_test(NAME ${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${script}
    $<TARGET_FILE:intomo_cli> ${T_BEFORE} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${T_AFTER})
  if(T_TIMEOUT)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT})
  endif()
  if(T_SERIAL)
    set_tests_properties(${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
endfunction()

# End to end through the command-line tool.
intomo_cli_test(cli cli_test.sh)

# Khronos glTF-Validator over clips the CLI writes (node, tests/node).
intomo_cli_test(gltf_validator gltf_validator_test.sh)

# A known chain of quintic segments (synth-voice chain), voiced by synth-voice
# --f0-in, fitted by the CLI.
add_test(NAME chain_audio COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/chain_audio_test.sh
  $<TARGET_FILE:intomo_cli> $<TARGET_FILE:synth_voice> ${PROJECT_BINARY_DIR})
set_tests_properties(chain_audio PROPERTIES TIMEOUT 120)

# Clips played in three.js GLTFLoader inside headless Chromium (tests/node).
intomo_cli_test(viewer viewer_test.sh SERIAL TIMEOUT 600 AFTER --require-rig)

# The preview page (--html) opened from file:// in headless Chromium and
# checked through its scripting API against the CSV (tests/node/preview_test.mjs),
# on the built-in figure and two characters; a 3 s take's page under 2 MB.
intomo_cli_test(preview_browser preview_test.sh
  SERIAL TIMEOUT 600 BEFORE $<TARGET_FILE:synth_voice>)

# Clips imported into Blender 3.4 (headless, the bundled glTF importer): the
# hand at every key against the CSV, for each test character and the seated
# figure (tests/blender_check.py).
intomo_cli_test(blender blender_test.sh SERIAL TIMEOUT 1200)

# The Blender add-on (blender/intomo_blender, docs/blender.md): the zip from
# `make blender-addon` installed and enabled in headless Blender 3.4, the
# operator on each test character (its hand against intomo's CSV for the
# exported armature, its bones against Blender's importer playing intomo's
# clip, and a stand-in intomo that keys every joint), Fit Again, and every
# refusal leaving the scene as it was (tests/blender_addon_check.py).
intomo_cli_test(blender_addon blender_addon_test.sh SERIAL TIMEOUT 1200)

# A user's character: the test characters and variants of them (naming
# conventions, IK helpers, scaled armatures, no hand, the left arm) posed by
# `intomo fit --character`, checked by the validator and in three.js.
intomo_cli_test(character_viewer character_test.sh SERIAL TIMEOUT 1200)

# The acceptance checks of issue 20 (docs/reach-checks.md): every test
# character, its variants and the built-in figure, fitted by the CLI and
# played in three.js (node) with the reach alone: clearance from the body,
# elbow, hand direction, wrist, the other arm, the head, the start, smoothness.
intomo_cli_test(reach_checks reach_checks_test.sh TIMEOUT 1800)
# The reach checks judged on clips made without intomo: reference reaches
# pass, deliberately bad ones fail the check they break.
add_test(NAME reach_checks_selftest COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reach_checks_selftest.sh
  ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(reach_checks_selftest PROPERTIES TIMEOUT 600)

# intomo record through ALSA's file plugin (capture devices made of raw
# audio in a temporary HOME): the kept take, its fit, Ctrl-C, and the
# interactive loop driven in tmux.
intomo_cli_test(record record_test.sh SERIAL TIMEOUT 600)

# The stages stay in order: no include or call climbs to a later stage, and no
# calls go round in a circle (tests/layers_check.py, on the built objects).
# python3 through env, so that it is found on the tests' PATH (below), not the
# developer's.
add_test(NAME layers COMMAND /usr/bin/env python3 ${CMAKE_CURRENT_SOURCE_DIR}/layers_check.py
  ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})

# The README's and docs' commands run as shown; docs/cli.md quotes --help and
# the man page's OPTIONS are what the option table makes.
intomo_cli_test(readme readme_test.sh)

# `cmake --install` into a temporary prefix; docs/example built against it
# with find_package(intomo) and with pkg-config, and run on a sample.
add_test(NAME install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh
  ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(install PROPERTIES TIMEOUT 180)

# The bad-input suite: broken and extreme files and options are refused cleanly.
add_executable(make_bad_inputs make_bad_inputs.c)
target_link_libraries(make_bad_inputs PRIVATE intomo_warnings m)
intomo_cli_test(bad_input bad_input_test.sh BEFORE $<TARGET_FILE:make_bad_inputs>)
# Bad character files (fit --character): refused cleanly, nothing written.
intomo_cli_test(bad_character bad_character_test.sh BEFORE $<TARGET_FILE:make_bad_inputs>)

# Hostile characters and odd outputs (issue 25): refused in one line or
# written right, as the user running the tests and (under root) as nobody.
intomo_cli_test(hostile_character hostile_character_test.sh
  TIMEOUT 600 BEFORE $<TARGET_FILE:make_bad_inputs>)
intomo_cli_test(hostile_output hostile_output_test.sh TIMEOUT 600)

# Inputs that once broke the library (fuzz/crashes/NAME, kept by fuzz/run.sh)
# replayed through their libFuzzer harness without libFuzzer; the decode
# harness also replays the sample voices, the character harness the test
# characters and its hand-made seeds, the fit harness the seeds fuzz/run.sh
# gives it (a copy in fuzz/seeds/fit).
foreach(harness decode analyse segment fit gltf character)
  file(GLOB inputs ${PROJECT_SOURCE_DIR}/fuzz/crashes/${harness}/*)
  if(harness STREQUAL "decode")
    file(GLOB samples ${PROJECT_SOURCE_DIR}/samples/*.wav)
    list(APPEND inputs ${samples})
  endif()
  if(harness STREQUAL "character")
    file(GLOB characters ${PROJECT_SOURCE_DIR}/tests/data/characters/*.glb
      ${PROJECT_SOURCE_DIR}/tests/data/characters/*.vrm
      ${PROJECT_SOURCE_DIR}/fuzz/seeds/character/*.gltf)
    list(APPEND inputs ${characters})
  endif()
  if(harness STREQUAL "fit")
    file(GLOB seeds ${PROJECT_SOURCE_DIR}/fuzz/seeds/fit/seed-*)
    list(APPEND inputs ${seeds})
  endif()
  if(inputs)
    add_executable(fuzz_replay_${harness} ${PROJECT_SOURCE_DIR}/fuzz/fuzz_${harness}.c fuzz_replay.c)
    target_include_directories(fuzz_replay_${harness} PRIVATE ${PROJECT_SOURCE_DIR}/src
      ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(fuzz_replay_${harness} PRIVATE intomo intomo_warnings m)
    add_test(NAME fuzz_replay_${harness} COMMAND fuzz_replay_${harness} ${inputs})
  endif()
endforeach()

# Realistic test voices (synth-voice fujisaki): Fujisaki-model intonation,
# micro-prosody, syllables (docs/realistic-voices.md); bench/realistic/run.sh
# scores the fit on them.
add_test(NAME realistic_voices COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/realistic_voices_test.sh
  $<TARGET_FILE:intomo_cli> $<TARGET_FILE:synth_voice> ${PROJECT_BINARY_DIR})
set_tests_properties(realistic_voices PROPERTIES TIMEOUT 600)

# The regression voices of issue 21 (synth-voice fujisaki --defect KIND): one
# per kind of tracking failure seen on real voices, checked against the true F0.
add_test(NAME regression_voices COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/regression_voices_test.sh
  $<TARGET_FILE:intomo_cli> $<TARGET_FILE:synth_voice> ${PROJECT_BINARY_DIR})
set_tests_properties(regression_voices PROPERTIES TIMEOUT 120)

# Real recorded voices from Debian packages (scripts/install-voices): intomo's
# F0 against Praat and the hand speed against Praat's pitch (bench/realvoices).
intomo_cli_test(real_voices real_voices_test.sh TIMEOUT 600)

# A new machine gets what the tests use (scripts/install-deps --list check,
# simulated on an empty package database). In the plain build every test runs
# with tests/exec_log.c preloaded, which logs each program a test starts; the
# deps test runs after all the others and checks the package of each one.
# Every test sees the system's PATH, not the developer's (a pyenv or
# /opt python3 there would hide a missing Debian package).
get_property(INTOMO_ALL_TESTS DIRECTORY PROPERTY TESTS)
set(INTOMO_TEST_PATH "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin")
if(NOT INTOMO_SANITIZE)
  add_library(intomo_exec_log SHARED exec_log.c)
  target_link_libraries(intomo_exec_log PRIVATE intomo_warnings ${CMAKE_DL_LIBS})
  set(INTOMO_EXEC_LOG ${CMAKE_CURRENT_BINARY_DIR}/exec.log)
  add_test(NAME exec_log_reset COMMAND ${CMAKE_COMMAND} -E rm -f ${INTOMO_EXEC_LOG})
  set_tests_properties(exec_log_reset PROPERTIES FIXTURES_SETUP exec_log)
  foreach(t IN LISTS INTOMO_ALL_TESTS)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT
      "PATH=${INTOMO_TEST_PATH}" "INTOMO_EXEC_LOG=${INTOMO_EXEC_LOG}"
      "LD_PRELOAD=$<TARGET_FILE:intomo_exec_log>")
    set_property(TEST ${t} APPEND PROPERTY FIXTURES_REQUIRED exec_log)
  endforeach()
  add_test(NAME deps COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deps_test.sh
    $<TARGET_FILE:intomo_cli> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${INTOMO_EXEC_LOG})
  set_tests_properties(deps PROPERTIES DEPENDS "${INTOMO_ALL_TESTS}" FIXTURES_REQUIRED exec_log
    ENVIRONMENT "PATH=${INTOMO_TEST_PATH}" TIMEOUT 900)
else()
  foreach(t IN LISTS INTOMO_ALL_TESTS)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "PATH=${INTOMO_TEST_PATH}")
  endforeach()
endif()
