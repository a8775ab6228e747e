# report: what the firmware saw, as PNG pictures (libpng) and an offline index.html (replay --report).
kp_component(kp_report SOURCES picture.cpp frame_pictures.cpp report_writer.cpp
  DEPS kp_perception kp_record kp_fmt PNG_STATIC)
kp_component_tests(kp_report_tests SOURCES tests/test_pictures.cpp DEPS kp_report kp_sim)
