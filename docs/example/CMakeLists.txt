# A program outside the intomo tree that uses an installed intomo:
#   cmake -S docs/example -B /tmp/example -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build /tmp/example && /tmp/example/fit_sample samples/two-accents.wav two.glb
# (PREFIX is where `make install` put intomo; not needed for /usr/local.)
cmake_minimum_required(VERSION 3.25)
# A C program: intomo::intomo brings libintomo.a's C++ runtime (Ceres and
# tinygltf are C++) itself; a project with CXX enabled links with the C++ driver.
project(intomo_example LANGUAGES C)

find_package(intomo 0.1 REQUIRED)

add_executable(fit_sample fit_sample.c)
target_link_libraries(fit_sample PRIVATE intomo::intomo)
set_target_properties(fit_sample PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(fit_sample PRIVATE -Wall -Wextra -Werror -Wstrict-prototypes
  -Wmissing-prototypes)
