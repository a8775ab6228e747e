# robot: what only runs on the robot: libfreenect capture, SocketCAN, sd_notify, the fixed-rate loop.
kp_component(kp_robot
  SOURCES
    clock.cpp
    freenect_driver.cpp
    freenect_source.cpp
    kinect_motor.cpp
    gpio_lines.cpp
    status_led.cpp
    can_transport.cpp
    sd_notify.cpp
    status_counters.cpp
    realtime.cpp
    live_loop.cpp
    run_loop.cpp
    record_loop.cpp
  DEPS kp_output PkgConfig::FREENECT PkgConfig::LIBUSB GPIOD_STATIC Threads::Threads ${CMAKE_DL_LIBS})
kp_component_tests(kp_robot_tests SOURCES tests/test_can_protocol.cpp tests/test_kinect_usb.cpp
  tests/test_stall_watch.cpp tests/test_status_counters.cpp DEPS kp_robot)
kp_component_tests(kp_fault_tests SOURCES tests/test_faults.cpp DEPS kp_robot kp_sim)
