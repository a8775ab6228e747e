# output: a processed frame as the protocol's CAN frames, and the poses and commands the controller sends.
kp_component(kp_output SOURCES can_encoder.cpp can_input.cpp publisher.cpp capture_clock.cpp
  match_clock.cpp station_output.cpp
  DEPS kp_config kp_record kp_protocol)
kp_component_tests(kp_output_tests SOURCES tests/test_capture_clock.cpp tests/test_match_clock.cpp
  tests/test_station_output.cpp
  DEPS kp_output)
