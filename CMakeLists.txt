# kinect-perception: build of the firmware library, the executable and the tests.
cmake_minimum_required(VERSION 3.25)
project(kinect_perception VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(KP_WERROR "Treat compiler warnings as errors" OFF)
option(KP_BUILD_TESTS "Build the tests" ON)
set(KP_MARCH "" CACHE STRING "Target CPU for -march (empty: the compiler's default); the bench preset: x86-64-v3")

# The same float expression gives the same bits wherever it is inlined (no fused multiply-add contraction):
# the fast paths and the reference implementation agree at every threshold, and x86 and ARM builds alike.
add_compile_options(-ffp-contract=off)
# Nothing reads errno after a math call: without it sqrt is one instruction and vectorises (same results).
add_compile_options(-fno-math-errno)
if(KP_MARCH)
  add_compile_options(-march=${KP_MARCH})
endif()

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 QUIET)
pkg_check_modules(FREENECT REQUIRED IMPORTED_TARGET libfreenect)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

set(KP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align -Wunused -Woverloaded-virtual
                -Wnull-dereference -Wformat=2 -Wimplicit-fallthrough)
if(KP_WERROR)
  list(APPEND KP_WARNINGS -Werror)
endif()

# The perception library: every stage, no I/O of its own except the dump reader and the config loader.
add_library(kp_core STATIC
  src/depth_model.cpp
  src/mount.cpp
  src/floor_fit.cpp
  src/field_filter.cpp
  src/labeling.cpp
  src/circle_fit.cpp
  src/classifier.cpp
  src/calibration.cpp
  src/calibrate_dump.cpp
  src/pipeline.cpp
  src/config.cpp
  src/dump_reader.cpp
  src/pose_log.cpp
  src/json_output.cpp
  src/scene_render.cpp
  src/dump_writer.cpp
  src/scoring.cpp
  src/scene_sets.cpp
  src/bench.cpp
  src/can_encoder.cpp
  src/can_log.cpp
  src/can_input.cpp
  src/freenect_source.cpp
  src/run_loop.cpp
  src/can_transport.cpp
  src/sd_notify.cpp
)
target_include_directories(kp_core PUBLIC include)
target_compile_options(kp_core PRIVATE ${KP_WARNINGS})
find_package(Threads REQUIRED)
target_link_libraries(kp_core PUBLIC Eigen3::Eigen fmt::fmt tomlplusplus::tomlplusplus PkgConfig::FREENECT PkgConfig::LIBUSB Threads::Threads ${CMAKE_DL_LIBS})

add_executable(kinect-perception src/main.cpp)
target_compile_options(kinect-perception PRIVATE ${KP_WARNINGS})
target_link_libraries(kinect-perception PRIVATE kp_core)
if(TARGET CLI11::CLI11)
  target_link_libraries(kinect-perception PRIVATE CLI11::CLI11)
endif()

if(KP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
