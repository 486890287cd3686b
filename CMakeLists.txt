cmake_minimum_required(VERSION 3.25)
project(intomo VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(INTOMO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(INTOMO_STATIC_DEPS "Link the programs built here with the static archives Debian ships beside \
the shared libraries (glog, gflags, SuiteSparse, BLAS, LAPACK, ...), tinygltf compiled in and, for \
the CLI, the C++ runtime static: every command starts faster (cmake/IntomoStaticTwins.cmake)" ON)
option(INTOMO_STATIC_CXX_RUNTIME "With INTOMO_STATIC_DEPS, link the CLI with -static-libstdc++ \
-static-libgcc (not in a sanitizer build)" ON)
option(INTOMO_SNDFILE_ON_DEMAND "The programs built here load libsndfile (and its seven codec \
libraries) when they first read or write audio, not at start (cmake/sndfile_on_demand.c)" ON)

find_package(Ceres 2.1 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# The pipeline loads the body on a second thread (src/pipeline/pipeline.c).
find_package(Threads REQUIRED)

find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile>=1.2)
pkg_check_modules(KISSFFT REQUIRED IMPORTED_TARGET kissfft-float)
# PortAudio: its header only. src/audio/capture.c loads the library at run time
# (dlopen), when a command records or lists the inputs.
pkg_check_modules(PORTAUDIO REQUIRED portaudio-2.0>=19)

if(INTOMO_STATIC_DEPS)
  include(cmake/IntomoStaticTwins.cmake)
  intomo_link_static_twins(Ceres::ceres PkgConfig::SNDFILE PkgConfig::KISSFFT)
endif()

# Warnings and sanitizers are attached to targets, not set globally.
add_library(intomo_warnings INTERFACE)
target_compile_options(intomo_warnings INTERFACE -Wall -Wextra -Werror
  $<$<COMPILE_LANGUAGE:C>:-Wstrict-prototypes -Wmissing-prototypes>)
if(INTOMO_SANITIZE)
  target_compile_options(intomo_warnings INTERFACE
    -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  target_link_options(intomo_warnings INTERFACE -fsanitize=address,undefined,float-cast-overflow)
endif()

# tinygltf: compiled here for the programs built here (INTOMO_STATIC_DEPS); the
# installed package names TinyGLTF::TinyGLTF, Debian's shared library.
set(INTOMO_TINYGLTF TinyGLTF::TinyGLTF)
if(INTOMO_STATIC_DEPS)
  intomo_compile_tinygltf(INTOMO_TINYGLTF_COMPILED)
  if(INTOMO_TINYGLTF_COMPILED)
    set(INTOMO_TINYGLTF $<BUILD_INTERFACE:${INTOMO_TINYGLTF_COMPILED}>
      $<INSTALL_INTERFACE:TinyGLTF::TinyGLTF>)
  endif()
endif()

# libsndfile: loaded on first use by the programs built here
# (INTOMO_SNDFILE_ON_DEMAND); the installed package names PkgConfig::SNDFILE.
set(INTOMO_SNDFILE PkgConfig::SNDFILE)
if(INTOMO_SNDFILE_ON_DEMAND)
  # The soname of the libsndfile pkg-config found: the file to load.
  find_library(INTOMO_SNDFILE_LIBRARY NAMES sndfile HINTS ${SNDFILE_LIBRARY_DIRS})
  mark_as_advanced(INTOMO_SNDFILE_LIBRARY)
  execute_process(COMMAND ${CMAKE_OBJDUMP} -p ${INTOMO_SNDFILE_LIBRARY}
    OUTPUT_VARIABLE INTOMO_SNDFILE_DYNAMIC ERROR_QUIET)
  string(REGEX MATCH "SONAME +([^\n ]+)" INTOMO_SNDFILE_SONAME_MATCH "${INTOMO_SNDFILE_DYNAMIC}")
  if(NOT CMAKE_MATCH_1)
    message(FATAL_ERROR "intomo: no soname in ${INTOMO_SNDFILE_LIBRARY} (objdump -p); configure "
      "with -DINTOMO_SNDFILE_ON_DEMAND=OFF")
  endif()
  add_library(intomo_sndfile_on_demand STATIC cmake/sndfile_on_demand.c)
  target_include_directories(intomo_sndfile_on_demand PRIVATE ${SNDFILE_INCLUDE_DIRS})
  target_compile_definitions(intomo_sndfile_on_demand PRIVATE
    INTOMO_SNDFILE_SONAME="${CMAKE_MATCH_1}")
  target_link_libraries(intomo_sndfile_on_demand PRIVATE intomo_warnings
    PUBLIC ${CMAKE_DL_LIBS})
  set_target_properties(intomo_sndfile_on_demand PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set(INTOMO_SNDFILE $<BUILD_INTERFACE:intomo_sndfile_on_demand>
    $<INSTALL_INTERFACE:PkgConfig::SNDFILE>)
endif()

# --- the preview page's assets (--html; src/outputs/preview.c) ---
include(cmake/IntomoPreviewAssets.cmake)
target_link_libraries(intomo_embed PRIVATE intomo_warnings)

add_library(intomo STATIC
  src/core/status.c
  src/core/bytes.c
  src/audio/decode.c
  src/audio/capture.c
  src/audio/take.c
  src/analysis/contour.c
  src/analysis/pitch.c
  src/analysis/segment.c
  src/motion/trajectory.c
  src/motion/fit.c
  src/motion/fit_ceres.cc
  src/body/rotation.c
  src/body/character.c
  src/body/figure.c
  src/body/pose.c
  src/outputs/output.c
  src/outputs/clip.c
  src/outputs/csv.c
  src/body/gltf_character.cc
  src/core/json.c
  src/core/text.c
  src/core/stats.c
  src/core/options.c
  src/core/parallel.c
  src/outputs/plot.c
  src/outputs/fit_json.c
  src/outputs/report.c
  src/outputs/preview.c
  src/pipeline/pipeline.c
  ${CMAKE_CURRENT_BINARY_DIR}/preview/preview_assets.c)
target_include_directories(intomo PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${PORTAUDIO_INCLUDE_DIRS})
target_compile_definitions(intomo PRIVATE INTOMO_VERSION_STRING="${PROJECT_VERSION}"
  INTOMO_THREE_VERSION="${INTOMO_THREE_VERSION}")
target_link_libraries(intomo
  PRIVATE $<BUILD_INTERFACE:intomo_warnings> Ceres::ceres ${INTOMO_TINYGLTF} nlohmann_json::nlohmann_json
          PkgConfig::KISSFFT ${INTOMO_SNDFILE} Threads::Threads ${CMAKE_DL_LIBS} m)
target_include_directories(intomo PRIVATE ${SNDFILE_INCLUDE_DIRS})
set_target_properties(intomo PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(intomo_cli src/cli/main.c src/cli/options.c src/cli/fit.c src/cli/record.c src/cli/say.c)
target_link_libraries(intomo_cli PRIVATE intomo intomo_warnings m)
# A shared library named on the link line but not used is not loaded.
target_link_options(intomo_cli PRIVATE LINKER:--as-needed)
# The C++ runtime linked static (GCC's runtime library exception allows it):
# only when no shared library on the link line needs libstdc++.so (tinygltf
# compiled in; UBSan's runtime needs it). PortAudio's JACK, which record
# loads at run time, brings its own libstdc++.so: it and intomo share no C++
# object, only PortAudio's C interface.
if(INTOMO_STATIC_CXX_RUNTIME AND INTOMO_STATIC_DEPS AND INTOMO_TINYGLTF_COMPILED
    AND NOT INTOMO_SANITIZE)
  target_link_options(intomo_cli PRIVATE -static-libstdc++ -static-libgcc)
  # GCC's unwinder (libgcc_eh.a) named right after the library, before its
  # dependencies: else _Unwind_RaiseException and _Unwind_Resume bind to
  # libunwind.so.8 (glog's, on the link line for the static glog), whose
  # unwinder valgrind finds reading below the stack pointer at every C++
  # exception.
  target_link_libraries(intomo_cli PRIVATE "-Wl,--push-state,-Bstatic" gcc_eh "-Wl,--pop-state")
endif()
set_target_properties(intomo_cli PROPERTIES OUTPUT_NAME intomo
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# The docs made from the option table (scripts/update-cli-docs).
add_executable(intomo_cli_docs scripts/cli_docs.c src/cli/options.c src/cli/say.c)
target_include_directories(intomo_cli_docs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/cli)
target_link_libraries(intomo_cli_docs PRIVATE intomo intomo_warnings m)
set_target_properties(intomo_cli_docs PROPERTIES OUTPUT_NAME intomo-cli-docs
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Test and sample tooling: the voice synthesiser (scripts/synth/main.c): hummed
# vowels with a known F0 track, Fujisaki-model voices, known motion chains.
add_executable(synth_voice scripts/synth/main.c scripts/synth/synth_cli.c
  scripts/synth/synth_random.c scripts/synth/synth_dsp.c scripts/synth/synth_output.c
  scripts/synth/hum.c scripts/synth/fujisaki_model.c scripts/synth/fujisaki_defect.c
  scripts/synth/fujisaki.c scripts/synth/chain.c)
target_link_libraries(synth_voice PRIVATE intomo intomo_warnings PkgConfig::SNDFILE m)
set_target_properties(synth_voice PROPERTIES OUTPUT_NAME synth-voice
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Benchmarks (not tests): `make bench`.
add_executable(bench_fit_scaling bench/fit_scaling.c bench/bench_clock.c)
target_include_directories(bench_fit_scaling PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
target_link_libraries(bench_fit_scaling PRIVATE intomo intomo_warnings m)
add_executable(bench_stage_timing bench/stage_timing.c bench/bench_clock.c)
target_link_libraries(bench_stage_timing PRIVATE intomo intomo_warnings m)
add_executable(bench_page_faults bench/page_faults.c bench/bench_clock.c)
target_link_libraries(bench_page_faults PRIVATE intomo_warnings)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# --- install ---
# `cmake --install BUILD_DIR [--prefix P]` (the Makefile's `make install`):
# the library, its headers, the CLI, its man page, a pkg-config file and a
# CMake package, so that another project can `find_package(intomo)` and link
# intomo::intomo (docs/example). libintomo.a is static, so its private link
# dependencies (Ceres, tinygltf, libsndfile, kissfft, libstdc++, libdl) travel
# with it: intomoConfig.cmake finds them again and intomo.pc lists them as
# private. PortAudio is not one of them: libintomo loads it at run time.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(INTOMO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/intomo CACHE STRING
  "Where the intomo CMake package files are installed, relative to the prefix")

# (intomo_warnings is linked as $<BUILD_INTERFACE:...>: our warning and
# sanitizer flags stay ours and are not exported.)
install(TARGETS intomo EXPORT intomoTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS intomo_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/intomo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h")
install(FILES docs/intomo.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

install(EXPORT intomoTargets NAMESPACE intomo:: DESTINATION ${INTOMO_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/intomoConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/intomoConfig.cmake
  INSTALL_DESTINATION ${INTOMO_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/intomoConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/intomoConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/intomoConfigVersion.cmake
  DESTINATION ${INTOMO_INSTALL_CMAKEDIR})

# intomo.pc is relocatable: its prefix is found from the file's own place
# (${pcfiledir}), so `cmake --install --prefix P` gives a working file at any P.
foreach(dir LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_${dir}}")
    set(INTOMO_PC_${dir} "${CMAKE_INSTALL_${dir}}")
  else()
    set(INTOMO_PC_${dir} "\${prefix}/${CMAKE_INSTALL_${dir}}")
  endif()
endforeach()
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(INTOMO_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH INTOMO_PC_UP "/_/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/_")
  string(REGEX REPLACE "/$" "" INTOMO_PC_UP "${INTOMO_PC_UP}")
  set(INTOMO_PC_PREFIX "\${pcfiledir}/${INTOMO_PC_UP}")
endif()
configure_file(cmake/intomo.pc.in ${CMAKE_CURRENT_BINARY_DIR}/intomo.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/intomo.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
# --- end install ---
