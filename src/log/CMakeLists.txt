# log: the process's logger on spdlog (levels, journald priorities, a never-blocking mode for the loop), and
# the progress line of long runs.
kp_component(kp_log SOURCES log.cpp progress.cpp DEPS kp_spdlog)
kp_component_tests(kp_log_tests SOURCES tests/test_log.cpp tests/test_progress.cpp DEPS kp_log)
