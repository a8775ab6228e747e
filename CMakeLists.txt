# kinect-perception: the firmware's components, the robot's executable, the developer tool and the tests.
cmake_minimum_required(VERSION 3.25)
project(kinect_perception VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(KP_WERROR "Treat compiler warnings as errors" OFF)
option(KP_BUILD_TESTS "Build the tests" ON)
option(KP_FUZZ "Build the libFuzzer targets (clang; the fuzz preset)" OFF)
option(KP_ROBOT_ONLY "Build the robot's executable alone (the board package): no simulator, bench or tests" OFF)
# fmt, spdlog and toml++ header-only: their sonames differ between Debian 12 and 13, so the package does not
# depend on them (the package builds turn it on; KP_ROBOT_ONLY implies it)
option(KP_PORTABLE_DEPS "Use fmt, spdlog and toml++ header-only (a package for Debian 12 and 13)" OFF)
if(KP_ROBOT_ONLY)
  set(KP_PORTABLE_DEPS ON)
endif()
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
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
pkg_check_modules(FREENECT REQUIRED IMPORTED_TARGET libfreenect)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
# kp_fmt, kp_spdlog, kp_toml: the libraries, or (KP_PORTABLE_DEPS) their headers alone
add_library(kp_fmt INTERFACE)
add_library(kp_spdlog INTERFACE)
add_library(kp_toml INTERFACE)
if(KP_PORTABLE_DEPS)
  target_link_libraries(kp_fmt INTERFACE fmt::fmt-header-only)
  get_target_property(kp_spdlog_inc spdlog::spdlog_header_only INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(kp_spdlog SYSTEM INTERFACE ${kp_spdlog_inc})
  target_compile_definitions(kp_spdlog INTERFACE SPDLOG_FMT_EXTERNAL)
  target_link_libraries(kp_spdlog INTERFACE fmt::fmt-header-only Threads::Threads)
  get_target_property(kp_toml_inc tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(kp_toml SYSTEM INTERFACE ${kp_toml_inc})
  target_compile_definitions(kp_toml INTERFACE TOML_HEADER_ONLY=1)
  # GCC 12 sees toml::table::is_inline() inlined on a toml::value<T> and warns of an out-of-bounds read that
  # the type check before it rules out (header-only toml++ 3.3 only)
  target_compile_options(kp_toml INTERFACE -Wno-array-bounds)
else()
  target_link_libraries(kp_fmt INTERFACE fmt::fmt)
  target_link_libraries(kp_spdlog INTERFACE spdlog::spdlog)
  target_link_libraries(kp_toml INTERFACE tomlplusplus::tomlplusplus)
endif()
# libgpiod 1.6 linked statically: Debian 13 has only libgpiod 2 (another soname and API)
pkg_check_modules(GPIOD REQUIRED libgpiod<2)
add_library(GPIOD_STATIC STATIC IMPORTED)
set_target_properties(GPIOD_STATIC PROPERTIES IMPORTED_LOCATION "${GPIOD_LIBDIR}/libgpiod.a"
  INTERFACE_INCLUDE_DIRECTORIES "${GPIOD_INCLUDEDIR}")

# libpng's header only: src/report opens the library when it first writes a picture (dlopen), so the package
# needs none to run and installs on Debian 12 and 13 alike (libpng16-16 there is libpng16-16t64 here, one soname)
pkg_check_modules(PNG16 REQUIRED libpng16)

set(KP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align -Wunused -Woverloaded-virtual
                -Wnull-dereference -Wformat=2 -Wimplicit-fallthrough)
if(KP_WERROR)
  list(APPEND KP_WARNINGS -Werror)
endif()
if(KP_ROBOT_ONLY)
  set(KP_BUILD_TESTS OFF)
endif()
if(KP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# kp_component(NAME SOURCES ... DEPS ...): a component's static library; its headers are in include/ beside
# the sources and reach only the components that link it, so the link lines are the dependency graph.
function(kp_component name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;DEPS")
  add_library(${name} STATIC ${arg_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(${name} PRIVATE ${KP_WARNINGS})
  target_link_libraries(${name} PUBLIC ${arg_DEPS})
endfunction()

# kp_component_tests(NAME SOURCES ... DEPS ...): a component's unit tests (CTest label unit).
function(kp_component_tests name)
  if(NOT KP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;DEPS")
  add_executable(${name} ${arg_SOURCES})
  target_compile_options(${name} PRIVATE ${KP_WARNINGS})
  target_link_libraries(${name} PRIVATE ${arg_DEPS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE KP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect")
  # 600 s: some render scenes, slow under qemu-user in the cross run
  gtest_discover_tests(${name} PROPERTIES LABELS unit TIMEOUT 600)
endfunction()

# From the bottom up; each component links only those below it.
add_subdirectory(include)        # protocol: the CAN contract (C99 header, DBC)
add_subdirectory(src/log)        # the logger (spdlog)
add_subdirectory(src/perception) # the paper's stages and the pipeline (Eigen only, no I/O)
add_subdirectory(src/config)     # the TOML configuration
add_subdirectory(src/record)     # dumps, pose logs, truth files, JSON Lines, candump logs
add_subdirectory(src/output)     # CAN frames of a processed frame, poses and commands received
add_subdirectory(src/calibrate)  # the Kinect's constants from a dump of known pawns
add_subdirectory(src/robot)      # capture, SocketCAN, sd_notify, the fixed-rate loop
add_subdirectory(src/report)     # replay --report: PNG pictures and an HTML page
add_subdirectory(src/apps/kinect-perception)
add_subdirectory(board)          # the package: unit, udev rules, config, board files (CPack DEB)
if(NOT KP_ROBOT_ONLY)
  add_subdirectory(src/sim)      # scene rendering and scene sets (developer side)
  add_subdirectory(src/eval)     # scoring and the bench (developer side)
  add_subdirectory(src/apps/kp-dev)
endif()

if(KP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(KP_FUZZ)
  add_subdirectory(tests/fuzz)   # libFuzzer targets of the parsers
endif()
