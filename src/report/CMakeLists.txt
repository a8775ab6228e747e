# report: what the firmware saw, as PNG pictures (libpng, opened at run time) and an offline index.html.
kp_component(kp_report SOURCES picture.cpp frame_pictures.cpp report_writer.cpp
  DEPS kp_perception kp_record kp_fmt ${CMAKE_DL_LIBS})
target_include_directories(kp_report SYSTEM PRIVATE ${PNG16_INCLUDE_DIRS})
kp_component_tests(kp_report_tests SOURCES tests/test_pictures.cpp DEPS kp_report kp_sim)
