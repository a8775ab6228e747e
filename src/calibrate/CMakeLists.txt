# calibrate: the Kinect's depth constants fitted from a dump of pawns at known spots, and the mount (pitch,
# roll, height) from the floor (used on the robot).
kp_component(kp_calibrate SOURCES calibrate_dump.cpp mount_fit.cpp station_fit.cpp DEPS kp_config kp_record)
kp_component_tests(kp_calibrate_tests SOURCES tests/test_mount_fit.cpp tests/test_station_fit.cpp DEPS kp_calibrate kp_sim)
