# record: the files the firmware reads and writes: fakenect dumps, pose logs, truth files, JSON Lines, candump.
kp_component(kp_record
  SOURCES
    dump_reader.cpp
    dump_writer.cpp
    dump_recorder.cpp
    pose_log.cpp
    truth.cpp
    json_output.cpp
    can_log.cpp
    line_output.cpp
  DEPS kp_perception kp_protocol kp_log kp_toml kp_fmt Threads::Threads)
kp_component_tests(kp_record_tests
  SOURCES tests/test_dump_reader.cpp tests/test_pose_log.cpp tests/test_json_output.cpp tests/test_truth.cpp
    tests/test_line_output.cpp tests/test_dump_recorder.cpp
  DEPS kp_record nlohmann_json::nlohmann_json)
