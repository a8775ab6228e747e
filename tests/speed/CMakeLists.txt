# Speed benchmark: Google Benchmark over fixed frames, with PCL and OpenCV as peers on the same mask; and the
# instruction-counting harness, built everywhere (arm64 included), that scripts/bench-speed runs under
# callgrind and qemu-aarch64.
add_executable(kp_icount icount.cpp speed_frames.cpp)
target_compile_options(kp_icount PRIVATE ${KP_WARNINGS})
target_compile_definitions(kp_icount PRIVATE
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect"
  KP_CONFIG_DIR="${PROJECT_SOURCE_DIR}/tests/data")
target_link_libraries(kp_icount PRIVATE kp_sim kp_config kp_output)
if(CMAKE_CROSSCOMPILING)
  return()  # the peers (PCL, OpenCV) and Google Benchmark are x86 -dev packages here
endif()

find_package(benchmark QUIET)
find_package(OpenCV QUIET COMPONENTS core imgproc)
find_package(PCL 1.10 QUIET COMPONENTS common search kdtree segmentation)
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  # PCL's and Eigen's allocations cross the library boundary; under ASan they are freed with a different
  # allocator and abort. The benchmark is not a sanitizer target.
  message(STATUS "kp_speed not built in a sanitizer build")
  return()
endif()
if(NOT benchmark_FOUND OR NOT OpenCV_FOUND OR NOT PCL_FOUND)
  message(STATUS "kp_speed not built: needs Google Benchmark, OpenCV and PCL (scripts/setup installs them)")
  return()
endif()

add_executable(kp_speed bench_speed.cpp speed_frames.cpp)
target_compile_options(kp_speed PRIVATE ${KP_WARNINGS})
# The harness is built for the baseline CPU like Debian's PCL: Eigen objects passed between the two must agree
# on alignment (with AVX, Eigen frees PCL's buffers with a different allocator and crashes). the components keep
# KP_MARCH.
if(KP_MARCH)
  set_source_files_properties(bench_speed.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64;-mtune=generic")
endif()
# PCL's and OpenCV's own headers are not ours to keep warning-free.
target_include_directories(kp_speed SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(kp_speed PRIVATE ${PCL_DEFINITIONS}
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect"
  KP_CONFIG_DIR="${PROJECT_SOURCE_DIR}/tests/data")
target_link_libraries(kp_speed PRIVATE kp_sim kp_eval kp_config benchmark::benchmark ${OpenCV_LIBS} ${PCL_LIBRARIES})

# The benchmark program works on every frame (a couple of iterations; no timing is asserted).
add_test(NAME Speed.BenchmarkRunsOnEveryFrame
  COMMAND kp_speed --frames 2 --benchmark_filter=-pcl_euclidean --benchmark_format=json
    --benchmark_out=${CMAKE_CURRENT_BINARY_DIR}/speed-smoke.json)
set_tests_properties(Speed.BenchmarkRunsOnEveryFrame PROPERTIES LABELS unit TIMEOUT 300)

# The per-frame JSON writer against nlohmann-json on the same object (docs/output.md quotes it).
add_executable(kp_json_speed bench_json.cpp)
target_compile_options(kp_json_speed PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_json_speed PRIVATE kp_record nlohmann_json::nlohmann_json benchmark::benchmark)
add_test(NAME Speed.JsonWriterBenchmarkRuns COMMAND kp_json_speed --benchmark_min_time=0.01)
set_tests_properties(Speed.JsonWriterBenchmarkRuns PROPERTIES LABELS unit TIMEOUT 120)
