# sim: a ray-casting renderer of Kinect v1 frames of a Eurobot field, and the bench's named scene sets.
kp_component(kp_sim SOURCES scene_render.cpp scene_sets.cpp tracking_set.cpp station_scene.cpp station_set.cpp
  DEPS kp_perception kp_record)
kp_component_tests(kp_sim_tests SOURCES tests/test_tracking_set.cpp DEPS kp_sim)
