# The developer tool: simulate (scene sets into fakenect dumps) and bench.
add_executable(kp-dev main.cpp)
target_compile_options(kp-dev PRIVATE ${KP_WARNINGS})
target_link_libraries(kp-dev PRIVATE kp_sim kp_eval nlohmann_json::nlohmann_json CLI11::CLI11)
set_target_properties(kp-dev PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
