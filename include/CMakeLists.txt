# protocol: the CAN contract with the motion controller, a C99 header (microcontrollers include it) and its DBC.
add_library(kp_protocol INTERFACE)
target_include_directories(kp_protocol INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
