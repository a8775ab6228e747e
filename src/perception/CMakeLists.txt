# perception: the paper's figure 2, stage by stage: depth model, mount, floor fit, field filter, labelling,
# circle fit, classifier, and the pipeline that wires them; the calibration fit of the depth constants.
kp_component(kp_perception
  SOURCES
    depth_model.cpp
    mount.cpp
    floor_fit.cpp
    field_filter.cpp
    labeling.cpp
    circle_fit.cpp
    classifier.cpp
    calibration.cpp
    pipeline.cpp
  DEPS Eigen3::Eigen)

# The tests render their frames with the simulator.
kp_component_tests(kp_perception_tests
  SOURCES
    tests/test_depth_model.cpp
    tests/test_mount.cpp
    tests/test_floor_fit.cpp
    tests/test_field_filter.cpp
    tests/test_labeling.cpp
    tests/test_circle_fit.cpp
    tests/test_classifier.cpp
    tests/test_calibration.cpp
  DEPS kp_perception kp_sim)
