# output: a processed frame as the protocol's CAN frames, and the poses and commands the controller sends.
kp_component(kp_output SOURCES can_encoder.cpp can_input.cpp publisher.cpp DEPS kp_config kp_record kp_protocol)
