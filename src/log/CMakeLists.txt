# log: the process's logger on spdlog (levels, journald priorities, a never-blocking mode for the loop).
kp_component(kp_log SOURCES log.cpp DEPS kp_spdlog)
kp_component_tests(kp_log_tests SOURCES tests/test_log.cpp DEPS kp_log)
