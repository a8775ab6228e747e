# config: the firmware's parameters, defaults in code, one TOML file over them, every key validated.
kp_component(kp_config SOURCES config.cpp DEPS kp_perception kp_protocol kp_log kp_toml kp_fmt)
kp_component_tests(kp_config_tests SOURCES tests/test_config.cpp DEPS kp_config)
