# Tests across components: the reference-equivalence test, end-to-end replays through the executables (label
# e2e), the protocol header as a motion controller compiles it, the VM test, the systemd unit, the bench.
# Each component's unit tests live in its own folder (src/*/tests).

# The fast pipeline against a plain per-pixel reference on rendered scenes.
add_executable(kp_reference_tests test_reference_equivalence.cpp reference_pipeline.cpp speed/speed_frames.cpp)
target_compile_options(kp_reference_tests PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_reference_tests PRIVATE kp_sim kp_config GTest::gtest_main)
target_compile_definitions(kp_reference_tests PRIVATE KP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect")
# (600 s: it renders five scenes, slow under qemu-user in the cross run)
gtest_discover_tests(kp_reference_tests PROPERTIES LABELS unit TIMEOUT 600)

add_executable(kp_e2e_tests
  test_e2e_synthetic.cpp
  test_e2e_real.cpp
  test_e2e_cli.cpp
)
target_compile_options(kp_e2e_tests PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_e2e_tests PRIVATE kp_sim kp_eval kp_config nlohmann_json::nlohmann_json GTest::gtest_main)
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " KP_EMULATOR)
target_compile_definitions(kp_e2e_tests PRIVATE
  KP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KP_EMULATOR="${KP_EMULATOR}"
  KP_FAKENECT_DIR="/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/fakenect"
  KP_BINARY="$<TARGET_FILE:kinect-perception>"
  KP_DEV_BINARY="$<TARGET_FILE:kp-dev>"
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect")
add_dependencies(kp_e2e_tests kinect-perception kp-dev)
gtest_discover_tests(kp_e2e_tests PROPERTIES LABELS e2e TIMEOUT 300)

# Its own executable: it replaces the global operator new to count allocations.
add_executable(kp_alloc_tests test_no_alloc.cpp)
target_compile_options(kp_alloc_tests PRIVATE ${KP_WARNINGS})
target_link_libraries(kp_alloc_tests PRIVATE kp_sim kp_config GTest::gtest_main)
target_compile_definitions(kp_alloc_tests PRIVATE
  KP_REAL_KINECT_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real-kinect")
gtest_discover_tests(kp_alloc_tests PROPERTIES LABELS unit TIMEOUT 120)

# The C99 protocol header as a motion controller compiles it: host gcc (compiled and run) and arm-none-eabi-gcc.
add_test(NAME CanHeader.CompilesAsC99AndRoundTrips
  COMMAND sh -c "gcc -std=c99 -Wall -Wextra -Werror -pedantic -DKP_CAN_HOSTED -I${PROJECT_SOURCE_DIR}/include \
    ${CMAKE_CURRENT_SOURCE_DIR}/can_c99.c -o ${CMAKE_CURRENT_BINARY_DIR}/can_c99 && ${CMAKE_CURRENT_BINARY_DIR}/can_c99")
add_test(NAME CanHeader.CompilesWithArmNoneEabiGcc
  COMMAND arm-none-eabi-gcc -std=c99 -Wall -Wextra -Werror -pedantic -ffreestanding -mcpu=cortex-m4 -mthumb -Os
    -I${PROJECT_SOURCE_DIR}/include -c ${CMAKE_CURRENT_SOURCE_DIR}/can_c99.c -o ${CMAKE_CURRENT_BINARY_DIR}/can_c99_m4.o)
set_tests_properties(CanHeader.CompilesAsC99AndRoundTrips CanHeader.CompilesWithArmNoneEabiGcc PROPERTIES LABELS unit)

# A replay's candump log decoded with the DBC by python3-canmatrix must match the replay's JSON detections.
add_test(NAME CanLog.DecodedWithTheDbcMatchesTheJson
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/can_decode_check.py $<TARGET_FILE:kinect-perception> $<TARGET_FILE:kp-dev>
    ${PROJECT_SOURCE_DIR}/include/kinect_perception_can.dbc ${CMAKE_CURRENT_BINARY_DIR}/can_decode_check
    ${CMAKE_CROSSCOMPILING_EMULATOR})
set_tests_properties(CanLog.DecodedWithTheDbcMatchesTheJson PROPERTIES LABELS e2e)

# Real SocketCAN on Debian's own kernel under qemu (vcan, candump, cansend/canplayer, tc tbf, a bus-off frame),
# gpio-sim, and the Kinect's motor device emulated on dummy_hcd (the probe drives kp::KinectMotor against it).
if(NOT CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_executable(kp_motor_probe vm/motor_probe.cpp)
  target_compile_options(kp_motor_probe PRIVATE ${KP_WARNINGS})
  target_link_libraries(kp_motor_probe PRIVATE kp_robot)
  add_test(NAME Vm.SocketCanOnDebiansKernel
    COMMAND ${PROJECT_SOURCE_DIR}/tests/vm/vm-test.sh $<TARGET_FILE:kinect-perception> $<TARGET_FILE:kp-dev>
      ${CMAKE_CURRENT_BINARY_DIR}/vm $<TARGET_FILE:kp_motor_probe>)
  set_tests_properties(Vm.SocketCanOnDebiansKernel PROPERTIES LABELS vm TIMEOUT 400)
endif()

# The board's systemd unit passes systemd-analyze verify.
add_test(NAME SystemdUnit.VerifiesClean
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_unit_check.sh ${PROJECT_SOURCE_DIR}/board/common/kinect-perception.service
    $<TARGET_FILE:kinect-perception>)
set_tests_properties(SystemdUnit.VerifiesClean PROPERTIES LABELS unit)

# The bench on small sets rendered with every sensor effect: minimum recall and precision.
add_test(NAME Bench.SmallSetsWithAllEffects
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/bench_check.py $<TARGET_FILE:kp-dev>
    ${CMAKE_CURRENT_BINARY_DIR}/bench_check ${CMAKE_CROSSCOMPILING_EMULATOR})
set_tests_properties(Bench.SmallSetsWithAllEffects PROPERTIES LABELS e2e TIMEOUT 1200)

add_subdirectory(speed)

# Replays of the demo dump and the seven real frames give the recorded JSON Lines and candump logs (wall-time
# fields masked): moves and splits of the code must not change any output.
add_test(NAME Replay.OutputMatchesTheRecordedDigests
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/replay_digests.py $<TARGET_FILE:kinect-perception>
    $<TARGET_FILE:kp-dev> ${PROJECT_SOURCE_DIR}/tests/data/replay-digests.txt
    ${CMAKE_CURRENT_BINARY_DIR}/replay_digests ${CMAKE_CROSSCOMPILING_EMULATOR})
set_tests_properties(Replay.OutputMatchesTheRecordedDigests PROPERTIES LABELS e2e TIMEOUT 900)

# A dispatching build (the default x86-64 one) runs its AVX2 copy of the stages on this machine's CPU; the
# same replays and the reference equivalence with the baseline stages forced (KP_SIMD=baseline).
add_test(NAME Replay.TheForcedBaselinePathMatchesTheRecordedDigests
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/replay_digests.py $<TARGET_FILE:kinect-perception>
    $<TARGET_FILE:kp-dev> ${PROJECT_SOURCE_DIR}/tests/data/replay-digests.txt
    ${CMAKE_CURRENT_BINARY_DIR}/replay_digests_baseline ${CMAKE_CROSSCOMPILING_EMULATOR})
add_test(NAME ReferenceEquivalence.TheForcedBaselinePathMatches COMMAND kp_reference_tests)
set_tests_properties(Replay.TheForcedBaselinePathMatchesTheRecordedDigests
  ReferenceEquivalence.TheForcedBaselinePathMatches PROPERTIES ENVIRONMENT KP_SIMD=baseline LABELS e2e TIMEOUT 900)

# The default x86-64 build on a CPU without AVX (qemu-user emulating "qemu64", plain x86-64): it picks the
# baseline stages, never executes an AVX instruction (qemu would stop it with SIGILL) and gives the same
# outputs. scripts/setup installs qemu-user-static.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND NOT CMAKE_CROSSCOMPILING AND NOT KP_MARCH
   AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  find_program(KP_QEMU_X86_64 NAMES qemu-x86_64-static qemu-x86_64 REQUIRED)
  add_test(NAME Replay.TheDefaultBuildRunsOnAnX86CpuWithoutAvx
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/replay_digests.py $<TARGET_FILE:kinect-perception>
      $<TARGET_FILE:kp-dev> ${PROJECT_SOURCE_DIR}/tests/data/replay-digests.txt
      ${CMAKE_CURRENT_BINARY_DIR}/replay_digests_qemu64 ${KP_QEMU_X86_64} -cpu qemu64)
  set_tests_properties(Replay.TheDefaultBuildRunsOnAnX86CpuWithoutAvx PROPERTIES LABELS e2e TIMEOUT 900)
endif()

# The sweep and the soak show a progress line on a terminal only (script(1) runs the host's binaries, and
# the soak's run starts threads, which the arm64 build cannot under qemu-user).
if(NOT CMAKE_CROSSCOMPILING)
  add_test(NAME Scripts.TheSweepAndTheSoakShowProgressOnATerminalOnly
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/progress_check.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/progress)
  set_tests_properties(Scripts.TheSweepAndTheSoakShowProgressOnATerminalOnly PROPERTIES LABELS e2e TIMEOUT 300)
endif()

# The robot's executable links no simulator or bench code.
add_test(NAME RobotBinary.HoldsNoSimulatorOrBenchCode
  COMMAND ${PROJECT_SOURCE_DIR}/tests/robot_symbols_check.sh ${CMAKE_NM} $<TARGET_FILE:kinect-perception>
    $<TARGET_FILE:kp_sim> $<TARGET_FILE:kp_eval>)
set_tests_properties(RobotBinary.HoldsNoSimulatorOrBenchCode PROPERTIES LABELS unit)
