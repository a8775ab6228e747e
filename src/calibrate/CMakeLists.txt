# calibrate: the Kinect's depth constants fitted from a dump of pawns at known spots (used on the robot).
kp_component(kp_calibrate SOURCES calibrate_dump.cpp DEPS kp_config kp_record)
