# eval: scoring against the truth like the paper's tables, and the bench over simulated constellations.
kp_component(kp_eval SOURCES scoring.cpp track_score.cpp station_score.cpp bench.cpp
  DEPS kp_calibrate kp_output kp_log kp_toml nlohmann_json::nlohmann_json)
kp_component_tests(kp_eval_tests SOURCES tests/test_track_score.cpp DEPS kp_eval)
