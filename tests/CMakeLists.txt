# Tests: unit tests per stage (label unit) and end-to-end replays (label e2e).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(kp_unit_tests
  test_depth_model.cpp
  test_mount.cpp
  test_floor_fit.cpp
  test_field_filter.cpp
  test_labeling.cpp
  test_circle_fit.cpp
  test_classifier.cpp
  test_config.cpp
  test_dump_reader.cpp
  test_pose_log.cpp
)
target_compile_options(kp_unit_tests PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_unit_tests PRIVATE kp_core GTest::gtest_main)
target_compile_definitions(kp_unit_tests PRIVATE KP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(kp_unit_tests PROPERTIES LABELS unit)

add_executable(kp_e2e_tests
  test_e2e_synthetic.cpp
  test_e2e_real.cpp
  test_e2e_cli.cpp
)
target_compile_options(kp_e2e_tests PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_e2e_tests PRIVATE kp_core GTest::gtest_main)
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " KP_EMULATOR)
target_compile_definitions(kp_e2e_tests PRIVATE
  KP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KP_EMULATOR="${KP_EMULATOR}"
  KP_BINARY="$<TARGET_FILE:kinect-perception>"
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect")
add_dependencies(kp_e2e_tests kinect-perception)
gtest_discover_tests(kp_e2e_tests PROPERTIES LABELS e2e)

# Its own executable: it replaces the global operator new to count allocations.
add_executable(kp_alloc_tests test_no_alloc.cpp)
target_compile_options(kp_alloc_tests PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_alloc_tests PRIVATE kp_core GTest::gtest_main)
target_compile_definitions(kp_alloc_tests PRIVATE
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect")
gtest_discover_tests(kp_alloc_tests PROPERTIES LABELS unit)
