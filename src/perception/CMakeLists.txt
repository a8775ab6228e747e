# perception: the paper's figure 2, stage by stage: depth model, mount, floor fit, field filter, labelling,
# circle fit, classifier, and the pipeline that wires them; the calibration fit of the depth constants.
kp_component(kp_perception
  SOURCES
    depth_model.cpp
    mount.cpp
    attitude.cpp
    floor_fit.cpp
    field_filter.cpp
    labeling.cpp
    circle_fit.cpp
    classifier.cpp
    tracker.cpp
    calibration.cpp
    pipeline.cpp
    simd_dispatch.cpp
  DEPS Eigen3::Eigen)

# The default x86-64 build also carries the vector stages built for x86-64-v3, picked at run time
# (simd::avx2_active(); docs/performance.md). The copy is linked into one relocatable object in which only the
# _avx2 entries stay global: its own inline and template functions (AVX2 code) are local to it, so the
# baseline code can never call one of them, and it may hold no static initialiser (it would run before the
# CPU is known). Not in sanitizer builds (their module constructors) nor where KP_MARCH is set.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND NOT KP_MARCH AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  add_library(kp_perception_avx2_objects OBJECT floor_fit.cpp field_filter.cpp labeling.cpp circle_fit.cpp
    classifier.cpp)
  target_compile_options(kp_perception_avx2_objects PRIVATE -march=x86-64-v3 ${KP_WARNINGS})
  target_compile_definitions(kp_perception_avx2_objects PRIVATE KP_SIMD_AVX2_COPY)
  target_include_directories(kp_perception_avx2_objects PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(kp_perception_avx2_objects PRIVATE Eigen3::Eigen)
  set(copy ${CMAKE_CURRENT_BINARY_DIR}/kp_perception_avx2.o)
  add_custom_command(OUTPUT ${copy}
    COMMAND ${CMAKE_LINKER} -r --force-group-allocation -o ${copy}.joined
      $<TARGET_OBJECTS:kp_perception_avx2_objects>
    COMMAND ${CMAKE_OBJCOPY} --wildcard --keep-global-symbol=*_avx2E* ${copy}.joined ${copy}
    COMMAND ${CMAKE_COMMAND} -DOBJECT=${copy} -DREADELF=${CMAKE_READELF} -DNM=${CMAKE_NM}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/check_avx2_copy.cmake
    DEPENDS kp_perception_avx2_objects $<TARGET_OBJECTS:kp_perception_avx2_objects> check_avx2_copy.cmake
    COMMAND_EXPAND_LISTS VERBATIM)
  set_source_files_properties(${copy} PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
  target_sources(kp_perception PRIVATE ${copy})
  target_compile_definitions(kp_perception PRIVATE KP_SIMD_DISPATCH)
endif()

# The tests render their frames with the simulator.
kp_component_tests(kp_perception_tests
  SOURCES
    tests/test_depth_model.cpp
    tests/test_mount.cpp
    tests/test_attitude.cpp
    tests/test_floor_fit.cpp
    tests/test_field_filter.cpp
    tests/test_labeling.cpp
    tests/test_circle_fit.cpp
    tests/test_classifier.cpp
    tests/test_tracker.cpp
    tests/test_calibration.cpp
    tests/test_simd.cpp
  DEPS kp_perception kp_sim)
