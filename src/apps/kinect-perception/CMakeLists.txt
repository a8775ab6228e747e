# The robot's executable: run, replay, calibrate, station, config, can-dbc. It links no simulator or bench code.
add_executable(kinect-perception main.cpp replay.cpp station.cpp)
target_compile_options(kinect-perception PRIVATE ${KP_WARNINGS})
target_compile_definitions(kinect-perception PRIVATE KP_VERSION="${PROJECT_VERSION}")
target_link_libraries(kinect-perception PRIVATE kp_robot kp_calibrate kp_report CLI11::CLI11)
install(TARGETS kinect-perception RUNTIME DESTINATION bin)
set_target_properties(kinect-perception PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
