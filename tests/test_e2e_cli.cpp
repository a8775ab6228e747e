// End-to-end through the executables: kp-dev simulate -> kinect-perception replay contract, exit statuses,
// bad input messages.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "kinect_perception_can.h"
#include "kp/dump_writer.hpp"
#include "kp/truth.hpp"
#include "kp/types.hpp"

namespace {

namespace fs = std::filesystem;

struct Result {
  int status = -1;
  std::string output;  // stdout and stderr
};

// The binary runs under timeout(1): a run that hangs (the arm64 build's threads under qemu-user) dies after
// 240 s instead of outliving the test when CTest kills it at 300 s.
Result run_binary(const std::string& binary, const std::string& args, const std::string& env) {
  Result r;
  const std::string cmd =
      env + " timeout -k 5 240 " + std::string(KP_EMULATOR) + " " + binary + " " + args + " 2>&1";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// The robot's executable.
Result run(const std::string& args, const std::string& env = "") {
  return run_binary(KP_BINARY, args, env);
}

// The developer tool (simulate, bench).
Result run_dev(const std::string& args) {
  return run_binary(KP_DEV_BINARY, args, "");
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = s.find(what); pos != std::string::npos; pos = s.find(what, pos + 1)) ++n;
  return n;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// STATUS messages of a candump -L log, decoded.
std::vector<kp_can_status> statuses(const std::string& log) {
  std::vector<kp_can_status> out;
  for (std::size_t pos = log.find(" can0 208#"); pos != std::string::npos;
       pos = log.find(" can0 208#", pos + 1)) {
    kp_can_frame f{};
    f.id = 0x208;
    const std::size_t data = pos + 10;
    while (f.dlc < 8 && data + 2 * f.dlc + 1 < log.size() && std::isxdigit(log[data + 2 * f.dlc])) {
      f.data[f.dlc] = static_cast<std::uint8_t>(std::stoul(log.substr(data + 2 * f.dlc, 2), nullptr, 16));
      ++f.dlc;
    }
    kp_can_status st{};
    if (kp_can_decode_status(&f, 0x200, &st) == KP_CAN_OK) out.push_back(st);
  }
  return out;
}

class Cli : public ::testing::Test {
 protected:
  // Per test (not per suite: a failed SetUpTestSuite only skips the tests, and skipped tests pass under
  // CTest).
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("kp_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const Result r =
        run_dev("simulate --scene-set demo --seed 1 --frames 4 --out " + (dir_ / "demo").string());
    ASSERT_EQ(r.status, 0) << r.output;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// On a terminal (script(1) gives the replay a pseudo-terminal) the replay draws its progress line; through a
// pipe it does not.
TEST_F(Cli, AReplayShowsItsProgressOnATerminalOnly) {
  if (!std::string(KP_EMULATOR).empty()) GTEST_SKIP() << "script(1) runs the host's binaries only";
  const std::string replay = std::string(KP_BINARY) + " replay " + (dir_ / "demo").string() + " --out " +
                             (dir_ / "p.jsonl").string();
  const Result tty = run_binary("", "script -qec '" + replay + "' /dev/null", "");
  ASSERT_EQ(tty.status, 0) << tty.output;
  EXPECT_NE(tty.output.find("replay 4/4 frames (100 %)"), std::string::npos) << tty.output;
  const Result pipe = run("replay " + (dir_ / "demo").string() + " --out " + (dir_ / "q.jsonl").string());
  ASSERT_EQ(pipe.status, 0) << pipe.output;
  EXPECT_EQ(pipe.output.find("frames/s"), std::string::npos) << pipe.output;
}

// record's progress: on a terminal the count of the frames asked for, through a pipe nothing.
TEST_F(Cli, RecordShowsItsProgressOnATerminalOnly) {
  if (!std::string(KP_EMULATOR).empty()) GTEST_SKIP() << "script(1) runs the host's binaries only";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const std::string record =
      env + " " + std::string(KP_BINARY) + " record " + (dir_ / "tty").string() + " --frames 3";
  const Result tty = run_binary("", "script -qec '" + record + "' /dev/null", "");
  ASSERT_EQ(tty.status, 0) << tty.output;
  EXPECT_NE(tty.output.find("record 3/3 frames (100 %)"), std::string::npos) << tty.output;
  const Result pipe = run("record " + (dir_ / "pipe").string() + " --frames 3", env);
  ASSERT_EQ(pipe.status, 0) << pipe.output;
  EXPECT_EQ(pipe.output.find("frames/s"), std::string::npos) << pipe.output;
}

TEST_F(Cli, ReplayWritesOneJsonLinePerFrameWithTheDemoElements) {
  const fs::path out = dir_ / "out.jsonl";
  const Result r = run("replay " + (dir_ / "demo").string() + " --pose 1500,150,90 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string j = slurp(out);
  EXPECT_EQ(count(j, "\n"), 4u);
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(count(j, "{\"frame\": " + std::to_string(k) + ", \"device_timestamp\": "), 1u);
  EXPECT_EQ(count(j, "\"device_timestamp\": 2000000,"), 1u);
  // the demo scene: 3 pawns, two pawns, king, king on pawn, robot in each frame
  EXPECT_EQ(count(j, "\"class\": \"pawn\""), 4u * 3u);
  EXPECT_EQ(count(j, "\"class\": \"two_pawns\""), 4u);
  EXPECT_EQ(count(j, "\"class\": \"king\""), 4u);
  EXPECT_EQ(count(j, "\"class\": \"king_on_pawn\""), 4u);
  EXPECT_EQ(count(j, "\"class\": \"robot\""), 4u);
  EXPECT_EQ(count(j, "\"x_mm\": "), 4u * 7u);  // field frame present with a pose
  EXPECT_EQ(count(j, "\"timing_us\": {"), 4u);
}

TEST_F(Cli, WithoutAPoseOnlyRobotFrameCentres) {
  const Result r = run("replay " + (dir_ / "demo").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(count(r.output, "\"x_mm\": "), 0u);
  EXPECT_GT(count(r.output, "\"robot_x_mm\": "), 4u);
}

TEST_F(Cli, PoseLogIsInterpolatedToFrames) {
  const fs::path log = dir_ / "pose.csv";
  std::ofstream(log) << "device_timestamp,x_mm,y_mm,heading_deg\n2000000,1500,150,90\n8000000,1500,150,90\n";
  const Result r = run("replay " + (dir_ / "demo").string() + " --pose-log " + log.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string key = "\"class\": \"king\", \"x_mm\": ";
  int kings = 0;
  for (std::size_t pos = r.output.find(key); pos != std::string::npos; pos = r.output.find(key, pos + 1)) {
    EXPECT_NEAR(std::strtod(r.output.c_str() + pos + key.size(), nullptr), 1300.0,
                15.0);  // the king's field x
    ++kings;
  }
  EXPECT_EQ(kings, 4);
}

TEST_F(Cli, PosesFromACanLogMoveTheFieldFrameOutput) {
  // POSE frames (id 0x201) as the motion controller sends them: (1500, 150, 90 deg), then 100 mm further in x
  const fs::path log = dir_ / "poses.log";
  std::ofstream(log) << "(1699999999.990000) can0 201#DC059600593D0A00\n"
                     << "(1700000000.050000) can0 201#40069600593D0B00\n"
                     << "(1700000000.051000) can0 123#00\n";  // someone else's frame: ignored
  const Result r = run("replay " + (dir_ / "demo").string() + " --can-in " + log.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string key = "\"class\": \"king\", \"x_mm\": ";
  std::vector<double> xs;
  for (std::size_t pos = r.output.find(key); pos != std::string::npos; pos = r.output.find(key, pos + 1))
    xs.push_back(std::strtod(r.output.c_str() + pos + key.size(), nullptr));
  ASSERT_EQ(xs.size(), 4u);
  EXPECT_NEAR(xs[0], 1300.0, 15.0);         // frame 0 at t = 0: the first pose
  EXPECT_NEAR(xs[3] - xs[0], 100.0, 15.0);  // frames after 50 ms: the second pose, 100 mm further
  const fs::path bad = dir_ / "bad.log";
  std::ofstream(bad) << "(1.0) can0 201#00112\n";
  const Result b = run("replay " + (dir_ / "demo").string() + " --can-in " + bad.string());
  EXPECT_EQ(b.status, 2);
  EXPECT_NE(b.output.find("bad.log:1:"), std::string::npos) << b.output;
}

// The run loop through the real libfreenect API, replaying the dump with fakenect (how CI tests this source).
TEST_F(Cli, RunReplaysADumpThroughFakenectToTheEnd) {
  const fs::path out = dir_ / "run.jsonl", can = dir_ / "run.log";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --pose 1500,150,90 --out " + out.string() + " --can-log " + can.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("end of dump: 4 frames processed, 4 delivered, 0 skipped, 0 dropped"),
            std::string::npos)
      << r.output;
  const std::string j = slurp(out);
  EXPECT_EQ(count(j, "\n"), 4u);
  EXPECT_EQ(count(j, "\"class\": \"pawn\""), 4u * 3u);  // the same elements as the replay finds
  EXPECT_EQ(count(j, "\"class\": \"king_on_pawn\""), 4u);
  const std::string c = slurp(can);
  EXPECT_EQ(count(c, " can0 20A#02"), 4u);  // one FRAME header (version 2) per frame
  EXPECT_GE(count(c, " can0 208#"), 1u);    // and status messages
}

// The accelerometer under fakenect: each frame gets the `a-` line beside its `d-` line, as replay pairs them.
// On a bouncing robot every frame's sample differs, so a frame paired with its neighbour's would show.
TEST_F(Cli, RunPairsEachFrameWithItsOwnAccelerometerSample) {
  const fs::path dump = dir_ / "moving";
  ASSERT_EQ(
      run_dev("simulate --scene-set moving --seed 2 --constellations 1 --frames 5 --out " + dump.string())
          .status,
      0);
  const fs::path replayed = dir_ / "replay.jsonl", ran = dir_ / "run.jsonl", can = dir_ / "run.log";
  ASSERT_EQ(run("replay " + (dump / "c0").string() + " --out " + replayed.string()).status, 0);
  const std::string env = "FAKENECT_PATH=" + (dump / "c0").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --out " + ran.string() + " --can-log " + can.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.find("reads zero"), std::string::npos) << r.output;
  std::ifstream a(replayed), b(ran);
  std::string la, lb;
  std::set<double> pitches;
  int frames = 0;
  while (std::getline(a, la) && std::getline(b, lb)) {
    const auto ja = nlohmann::json::parse(la)["attitude"], jb = nlohmann::json::parse(lb)["attitude"];
    EXPECT_EQ(jb["accel"], "used") << lb;
    EXPECT_EQ(ja["accel_pitch_deg"], jb["accel_pitch_deg"]) << frames;
    EXPECT_EQ(ja["pitch_deg"], jb["pitch_deg"]) << frames;
    pitches.insert(jb["accel_pitch_deg"].get<double>());
    ++frames;
  }
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(pitches.size(), 5u);  // (the bounce: five different samples)
  const auto st = statuses(slurp(can));
  ASSERT_FALSE(st.empty());
  EXPECT_TRUE(st.back().flags & KP_CAN_FLAG_ACCEL);
}

// A Kinect whose accelerometer reads zeros (a 1473): said once, the floor fit alone aims the frames, STATUS
// has the accelerometer flag clear and the floor flag set.
TEST_F(Cli, RunOnAZeroAccelerometerSaysSoAndUsesTheFloorAlone) {
  for (const auto& e : fs::directory_iterator(dir_ / "demo"))
    if (e.path().filename().string().rfind("a-", 0) == 0)
      std::ofstream(e.path(), std::ios::binary) << std::string(12, '\0');
  const fs::path ran = dir_ / "run.jsonl", can = dir_ / "run.log";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --pose 1500,150,90 --out " + ran.string() + " --can-log " + can.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(count(r.output, "the accelerometer reads zero"), 1u) << r.output;
  const std::string j = slurp(ran);
  EXPECT_EQ(count(j, "\"accel\": \"zero\""), 4u) << j;
  EXPECT_EQ(count(j, "\"floor_used\": true"), 4u) << j;
  EXPECT_EQ(count(j, "\"class\": \"pawn\""), 4u * 3u);  // the same elements
  const auto st = statuses(slurp(can));
  ASSERT_FALSE(st.empty());
  EXPECT_FALSE(st.back().flags & KP_CAN_FLAG_ACCEL);
  EXPECT_TRUE(st.back().flags & KP_CAN_FLAG_FLOOR);
  EXPECT_NEAR(st.back().pitch_quarter_deg * 0.25, 14.5, 0.5);  // the floor's pitch, not 0
}

// No Kinect on this machine: the loop keeps publishing its status (sensor = none) at 30 Hz and stops cleanly.
TEST_F(Cli, RunWithoutAKinectKeepsPublishingStatus) {
  const fs::path can = dir_ / "nodev.log";
  const Result r = run("run --can-log " + can.string(), "timeout --preserve-status -s TERM 2");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("no Kinect"), std::string::npos) << r.output;
  const std::string c = slurp(can);
  EXPECT_GE(count(c, " can0 208#1001"), 20u);  // STATUS, flags "enabled", sensor 1 = none
  EXPECT_EQ(count(c, " can0 20A#"), 0u);       // and no frames
  // the bus learns of the stop from a last STATUS, not from silence: enabled 0, sensor stopped
  const std::vector<kp_can_status> st = statuses(c);
  ASSERT_FALSE(st.empty());
  EXPECT_EQ(st.back().sensor, KP_CAN_SENSOR_STOPPED);
  EXPECT_EQ(st.back().flags & KP_CAN_FLAG_ENABLED, 0u);
  EXPECT_EQ(st[st.size() - 2].sensor, KP_CAN_SENSOR_NONE);
}

// SIGTERM while the capture thread is inside a libfreenect call that does not return (fakenect sleeping
// through a 6 s gap of its dump): the last STATUS still goes out, and the firmware exits within about a
// second of the signal, with status 1 and a message, instead of waiting for the call.
TEST_F(Cli, RunExitsWithinASecondWhenLibfreenectDoesNotReturn) {
  kp::DumpWriter w;
  std::string err;
  ASSERT_TRUE(w.open((dir_ / "hang").string(), err)) << err;
  std::vector<std::uint16_t> raw(kp::kPixels, 900);
  for (int k = 0; k < 4; ++k) {
    const double t = 1700000000.0 + k / 30.0 + (k >= 2 ? 6.0 : 0.0);
    ASSERT_TRUE(w.write_depth(raw.data(), t, 2000000u * (k + 1u), err)) << err;
  }
  ASSERT_TRUE(w.close(err)) << err;
  const fs::path can = dir_ / "hang.log";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "hang").string() +
                          " LD_LIBRARY_PATH=" KP_FAKENECT_DIR " timeout --preserve-status -s TERM 1";
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = run("run --can-log " + can.string(), env);
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("the capture thread did not stop within 0.8 s"), std::string::npos) << r.output;
  EXPECT_LT(took_s, 4.0);  // the gap alone is 6 s (a bound far above the 1.8 s expected, not a timing test)
  const std::vector<kp_can_status> st = statuses(slurp(can));
  ASSERT_FALSE(st.empty());
  EXPECT_EQ(st.back().sensor, KP_CAN_SENSOR_STOPPED);
  EXPECT_EQ(st.back().flags & KP_CAN_FLAG_ENABLED, 0u);
}

// A sensor that sees nothing (covered, or everything too close) is flagged blind in FRAME and STATUS.
TEST_F(Cli, RunFlagsABlindSensor) {
  kp::DumpWriter w;
  std::string err;
  ASSERT_TRUE(w.open((dir_ / "blind").string(), err)) << err;
  std::vector<std::uint16_t> raw(kp::kPixels, kp::kRawNoReading);
  for (int k = 0; k < 3; ++k)
    ASSERT_TRUE(w.write_depth(raw.data(), 1700000000.0 + k / 30.0, 2000000u * (k + 1u), err)) << err;
  ASSERT_TRUE(w.close(err)) << err;
  const fs::path can = dir_ / "blind.log";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "blind").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --can-log " + can.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string c = slurp(can);
  EXPECT_EQ(count(c, " can0 20A#02"), 3u);
  std::size_t blind_frames = 0;
  for (std::size_t pos = c.find(" can0 20A#"); pos != std::string::npos;
       pos = c.find(" can0 20A#", pos + 1)) {
    const unsigned flags = static_cast<unsigned>(std::stoul(c.substr(pos + 16, 2), nullptr, 16));
    blind_frames += (flags & KP_CAN_FLAG_BLIND) ? 1u : 0u;
  }
  EXPECT_EQ(blind_frames, 3u);
}

// A Kinect that is open but sends nothing (fakenect replaying a dump with a 1.2 s gap, as libfreenect's dead
// transfers would): STATUS says stalled after two frame periods, the device is closed and reopened after the
// configured stall time, and the frames after the gap are processed.
TEST_F(Cli, RunReportsAStalledKinectAndReopensIt) {
  kp::DumpWriter w;
  std::string err;
  ASSERT_TRUE(w.open((dir_ / "gap").string(), err)) << err;
  std::vector<std::uint16_t> raw(kp::kPixels, 900);
  for (int k = 0; k < 6; ++k) {
    const double t = 1700000000.0 + k / 30.0 + (k >= 3 ? 1.2 : 0.0);
    ASSERT_TRUE(w.write_depth(raw.data(), t, 2000000u * (k + 1u), err)) << err;
  }
  ASSERT_TRUE(w.close(err)) << err;
  const fs::path cfg = dir_ / "stall.toml", can = dir_ / "stall.log";
  std::ofstream(cfg) << "[run]\nstall_reopen_s = 0.5\n";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "gap").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --config " + cfg.string() + " --can-log " + can.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("no frame for 500 ms or more with the Kinect open: closing and reopening it"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("end of dump: 6 frames processed, 6 delivered, 0 skipped, 0 dropped, "),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find(" deadline misses, 1 reopens (1 after a stall)"), std::string::npos) << r.output;
  std::size_t stalled = 0, ok = 0;
  for (const kp_can_status& st : statuses(slurp(can))) {
    stalled += st.sensor == KP_CAN_SENSOR_STALLED;
    ok += st.sensor == KP_CAN_SENSOR_OK;
  }
  EXPECT_GE(stalled, 20u);  // 1.2 s at 30 Hz, less the two periods before a stall shows
  EXPECT_GE(ok, 1u);
}

// Field positions of one replay's detections, frame by frame.
std::vector<std::vector<std::pair<double, double>>> field_positions(const std::string& jsonl) {
  std::vector<std::vector<std::pair<double, double>>> out;
  std::istringstream in(jsonl);
  for (std::string line; std::getline(in, line);) {
    const nlohmann::json j = nlohmann::json::parse(line);
    auto& frame = out.emplace_back();
    for (const auto& d : j["detections"])
      if (d.contains("x_mm")) frame.emplace_back(d["x_mm"].get<double>(), d["y_mm"].get<double>());
  }
  return out;
}

// The median distance of each detection from the same element's position in the reference replay (the nearest
// detection of the same frame within 150 mm); how many were compared in n.
double median_shift(const std::vector<std::vector<std::pair<double, double>>>& got,
                    const std::vector<std::vector<std::pair<double, double>>>& ref, std::size_t& n) {
  std::vector<double> shifts;
  for (std::size_t f = 0; f < got.size() && f < ref.size(); ++f) {
    for (const auto& [x, y] : got[f]) {
      double best = 1e9;
      for (const auto& [rx, ry] : ref[f]) best = std::min(best, std::hypot(x - rx, y - ry));
      if (best < 150.0) shifts.push_back(best);
    }
  }
  n = shifts.size();
  if (shifts.empty()) return 1e9;
  std::nth_element(shifts.begin(), shifts.begin() + static_cast<std::ptrdiff_t>(shifts.size() / 2),
                   shifts.end());
  return shifts[shifts.size() / 2];
}

// A robot driving at 0.5 m/s and turning at 90 deg/s (kp-dev's turning set: frames exposed at f / 30 s,
// stamped on arrival 33.3 ms later as a recorder does, poses exact, sent at 100 Hz in a candump log as the
// bus delivers them). With the capture-time compensation, static elements' field positions stay within 10 mm
// of those the exact per-frame poses give; looked up at the arrival (run.exposure_to_arrival_ms = 0) they
// shift by over 30 mm.
TEST_F(Cli, PosesAtTheExposureKeepStaticElementsInPlaceWhileTurning) {
  const fs::path set = dir_ / "turning";
  Result r =
      run_dev("simulate --scene-set turning --seed 3 --constellations 1 --frames 20 --out " + set.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path dump = set / "c0";
  kp::Truth truth;
  std::string err;
  ASSERT_TRUE(kp::read_truth((dump / "truth.toml").string(), truth, err)) << err;
  ASSERT_EQ(truth.frames.size(), 20u);
  {
    std::ofstream csv(dir_ / "exact.csv");  // the reference: each frame's true pose, by device timestamp
    for (std::size_t f = 0; f < truth.frames.size(); ++f) {
      const kp::Pose2D& p = truth.frames[f].true_pose;
      csv << 2000000u * (f + 1) << ',' << p.x_mm << ',' << p.y_mm << ','
          << p.heading_rad * 180.0 / 3.14159265358979 << '\n';
    }
  }
  std::ofstream(dir_ / "lag0.toml") << "[run]\nexposure_to_arrival_ms = 0.0\n";
  const std::string d = dump.string(), can = " --can-in " + (dump / "poses.can").string();
  ASSERT_EQ(run("replay " + d + " --pose-log " + (dir_ / "exact.csv").string() + " --out " +
                (dir_ / "exact.jsonl").string())
                .status,
            0);
  ASSERT_EQ(run("replay " + d + can + " --out " + (dir_ / "exposure.jsonl").string()).status, 0);
  ASSERT_EQ(run("replay " + d + can + " --config " + (dir_ / "lag0.toml").string() + " --out " +
                (dir_ / "arrival.jsonl").string())
                .status,
            0);
  const auto ref = field_positions(slurp(dir_ / "exact.jsonl"));
  std::size_t n_exposure = 0, n_arrival = 0;
  const double at_exposure = median_shift(field_positions(slurp(dir_ / "exposure.jsonl")), ref, n_exposure);
  const double at_arrival = median_shift(field_positions(slurp(dir_ / "arrival.jsonl")), ref, n_arrival);
  std::printf(
      "median shift of static elements: %.1f mm at the exposure (%zu), %.1f mm at the arrival (%zu)\n",
      at_exposure, n_exposure, at_arrival, n_arrival);
  EXPECT_GE(n_exposure, 20u);
  EXPECT_LE(at_exposure, 10.0);
  EXPECT_GT(at_arrival, 30.0);
}

// The systemd notify protocol, tested without systemd: a datagram socket as NOTIFY_SOCKET.
TEST_F(Cli, RunTellsSystemdReadyWatchdogAndStopping) {
  const fs::path sock = dir_ / "notify.sock";
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, sock.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string env = "NOTIFY_SOCKET=" + sock.string() +
                          " WATCHDOG_USEC=20000 FAKENECT_PATH=" + (dir_ / "demo").string() +
                          " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --pose 1500,150,90", env);
  ASSERT_EQ(r.status, 0) << r.output;
  std::string got;
  char buf[256];
  ssize_t n;
  while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) got += std::string(buf, static_cast<std::size_t>(n)) + "|";
  ::close(fd);
  EXPECT_EQ(got.rfind("READY=1|", 0), 0u) << got;  // first
  EXPECT_NE(got.find("WATCHDOG=1|"), std::string::npos) << got;
  EXPECT_NE(got.find("STOPPING=1|"), std::string::npos) << got;
}

// Real-time settings the system refuses are reported, and the loop runs without them.
TEST_F(Cli, RefusedRealtimeSettingsAreReported) {
  if (::geteuid() != 0 || std::system("command -v setpriv >/dev/null") != 0)
    GTEST_SKIP() << "needs root and setpriv";
  fs::permissions(dir_, fs::perms::all, fs::perm_options::add);
  const std::string env =
      "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR +
      " setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all --bounding-set=-all";
  const Result r = run("run --fifo 40 --pose 1500,150,90", env);
  if (r.output.find("Permission denied") != std::string::npos)
    GTEST_SKIP() << "the build is not readable by nobody";
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("SCHED_FIFO priority 40 refused"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("end of dump: 4 frames processed"), std::string::npos) << r.output;
}

// The capture thread and the loop each get their own scheduling from the config, as the kernel reports it:
// the capture thread no longer inherits the loop's CPU pin and priority. Needs root (SCHED_FIFO).
TEST_F(Cli, TheCaptureThreadAndTheLoopGetTheirOwnScheduling) {
  if (::geteuid() != 0 || std::system("chrt -f 1 true 2>/dev/null") != 0) GTEST_SKIP() << "needs SCHED_FIFO";
  const fs::path cfg = dir_ / "rt.toml";
  std::ofstream(cfg) << "[run]\nfifo_priority = 30\ncpu = 0\ncapture_fifo_priority = 55\n";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --config " + cfg.string() + " --pose 1500,150,90", env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("loop thread: SCHED_FIFO priority 30, CPUs 0\n"), std::string::npos) << r.output;
  const long cpus = ::sysconf(_SC_NPROCESSORS_ONLN);
  const std::string all = cpus > 1 ? "0-" + std::to_string(cpus - 1) : "0";
  EXPECT_NE(r.output.find("capture thread: SCHED_FIFO priority 55, CPUs " + all + "\n"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("capture thread: SCHED_FIFO priority 55 is at or above 50"), std::string::npos)
      << r.output;
}

TEST_F(Cli, BadArgumentsAndConfigExit2WithTheKeyAndRange) {
  EXPECT_EQ(run("").status, 2);
  EXPECT_EQ(run("replay").status, 2);
  EXPECT_EQ(run("replay " + (dir_ / "demo").string() + " --bogus").status, 2);
  const fs::path log = dir_ / "p2.csv";
  std::ofstream(log) << "2000000,0,0,0\n";
  EXPECT_EQ(run("replay " + (dir_ / "demo").string() + " --pose 1,2,3 --pose-log " + log.string()).status, 2);
  Result r = run("replay " + (dir_ / "demo").string() + " --pose 1,2");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("X_MM,Y_MM,HEADING_DEG"), std::string::npos);
  const fs::path cfg = dir_ / "bad.toml";
  std::ofstream(cfg) << "[mount]\npitch_deg = 95\n";
  r = run("replay " + (dir_ / "demo").string() + " --config " + cfg.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("mount.pitch_deg = 95 out of range [-45, 90] (deg)"), std::string::npos)
      << r.output;
  r = run("config --check " + cfg.string());
  EXPECT_EQ(r.status, 2);
  // every number option refuses NaN and the infinities before anything starts (CLI::Range alone lets NaN
  // through); the parse ends before run opens a device
  for (const char* opt : {"--rate", "--tx-burst", "--max-frames", "--fifo", "--cpu"}) {
    for (const char* v : {"nan", "NaN", "inf", "-inf", "1e400"}) {
      r = run(std::string("run --can-log /dev/null ") + opt + " " + v);
      EXPECT_EQ(r.status, 2) << opt << " " << v << ": " << r.output;
    }
  }
  EXPECT_NE(run("run --rate nan").output.find("--rate: must be a finite number"), std::string::npos);
}

TEST_F(Cli, UnreadableDumpExits1AndACorruptFrameLosesNothingElse) {
  Result r = run("replay " + (dir_ / "missing").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("is not a directory"), std::string::npos);
  // copy the demo and corrupt its second frame's pixel values
  const fs::path bad = dir_ / "bad";
  fs::copy(dir_ / "demo", bad);
  std::string second;
  std::istringstream idx(slurp(bad / "INDEX.txt"));
  std::string line;
  int depth = 0;
  while (std::getline(idx, line))
    if (line[0] == 'd' && ++depth == 2) second = line;
  {
    std::fstream f(bad / second, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(17 + 1000);
    f.write("\xff\xff", 2);
  }
  r = run("replay " + bad.string() + " --pose 1500,150,90");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(count(r.output, "\"error\": \"dump: "), 1u);
  EXPECT_EQ(count(r.output, "\"class\": \"king\""), 3u);  // the other three frames are all there
  EXPECT_NE(r.output.find("above the 11-bit maximum 2047"), std::string::npos);
}

// A recording cut short (recorder killed, card full): its last depth file is truncated. Every complete frame
// is replayed, the short one is an "error" line naming the file, and the exit status is 1.
// An accelerometer file cut short: a warning naming it, and its frame replayed without the sample.
TEST_F(Cli, AReplayWithABadAccelerometerFileWarnsAndLosesNoFrame) {
  std::vector<fs::path> accel;
  for (const auto& e : fs::directory_iterator(dir_ / "demo"))
    if (e.path().filename().string().rfind("a-", 0) == 0) accel.push_back(e.path());
  ASSERT_EQ(accel.size(), 4u);
  std::sort(accel.begin(), accel.end());
  fs::resize_file(accel[1], 5);
  const Result r = run("replay " + (dir_ / "demo").string() + " --pose 1500,150,90");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find(accel[1].filename().string() + ": not the 12 bytes of an accelerometer file"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(count(r.output, "\"accel\": \"used\""), 3u);
  EXPECT_EQ(count(r.output, "\"accel\": \"none\""), 1u);
  EXPECT_EQ(count(r.output, "\"class\": \"king_on_pawn\""), 4u);  // every frame still there
}

TEST_F(Cli, AReplayOfADumpCutShortKeepsEveryCompleteFrame) {
  const fs::path cut = dir_ / "cut";
  fs::copy(dir_ / "demo", cut);
  std::string last;
  std::istringstream idx(slurp(cut / "INDEX.txt"));
  for (std::string line; std::getline(idx, line);)
    if (line[0] == 'd') last = line;
  fs::resize_file(cut / last, 300000);
  const Result r = run("replay " + cut.string() + " --pose 1500,150,90");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_EQ(count(r.output, "\"error\": \"dump: "), 1u) << r.output;
  EXPECT_NE(r.output.find(last + " is 300000 bytes, a depth file has 614417"), std::string::npos) << r.output;
  EXPECT_EQ(count(r.output, "\"class\": \"king\""), 3u);  // the three complete frames
}

// The command prefix that runs what follows with DIR a 4 KiB tmpfs (a full disk after two JSON lines) in a
// mount namespace of its own, copies what it wrote to COPY and keeps its exit status; "" if this machine
// cannot make one.
std::string on_a_full_disk(const fs::path& dir, const fs::path& copy) {
  if (std::system("unshare -rm true 2>/dev/null") != 0) return "";
  fs::create_directories(dir);
  fs::create_directories(copy);
  return "unshare -rm sh -c 'mount -t tmpfs -o size=4k tmpfs " + dir.string() +
         " && \"$0\" \"$@\"; rc=$?; cp " + dir.string() + "/* " + copy.string() + "/; exit $rc'";
}

// Every line of a JSON Lines file parses, and the file ends with a complete line.
void expect_complete_json_lines(const std::string& text, std::size_t at_least) {
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  std::istringstream in(text);
  std::size_t n = 0;
  for (std::string line; std::getline(in, line); ++n) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << line;
  }
  EXPECT_GE(n, at_least);
}

// A full disk: a clear message, exit status 1, and what was written ends with a complete line, in replay
// (written as it goes) and in run (written by a thread behind a bounded queue).
TEST_F(Cli, AFullDiskGivesAClearMessageExit1AndCompleteLines) {
  const std::string replay_full = on_a_full_disk(dir_ / "full1", dir_ / "copy1");
  if (replay_full.empty()) GTEST_SKIP() << "no mount namespace (unshare -rm) on this machine";
  Result r = run("replay " + (dir_ / "demo").string() + " --pose 1500,150,90 --out " +
                     (dir_ / "full1" / "out.jsonl").string(),
                 replay_full);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("No space left on device (what it holds ends with a complete line)"),
            std::string::npos)
      << r.output;
  expect_complete_json_lines(slurp(dir_ / "copy1" / "out.jsonl"), 1);
  const std::string run_full = on_a_full_disk(dir_ / "full2", dir_ / "copy2");
  const std::string env =
      "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR " " + run_full;
  r = run("run --pose 1500,150,90 --out " + (dir_ / "full2" / "out.jsonl").string(), env);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("No space left on device (what it holds ends with a complete line)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("end of dump: 4 frames processed"), std::string::npos)
      << r.output;  // the loop went on
  expect_complete_json_lines(slurp(dir_ / "copy2" / "out.jsonl"), 1);
}

// Frames no Kinect gives: noise over the whole 11-bit range, values above it, all zero, all "no reading".
// The replay goes on past the bad frame and every line it writes is JSON.
void write_garbage_dump(const fs::path& dir) {
  kp::DumpWriter w;
  std::string err;
  ASSERT_TRUE(w.open(dir.string(), err)) << err;
  std::mt19937 rng(11);
  std::vector<std::uint16_t> raw(kp::kPixels);
  const std::uint16_t highest[] = {2047, 65535, 0, 2047};
  for (int f = 0; f < 4; ++f) {
    std::uniform_int_distribution<int> v(f == 3 ? 2047 : 0, highest[f]);
    for (std::uint16_t& x : raw) x = static_cast<std::uint16_t>(v(rng));
    ASSERT_TRUE(w.write_depth(raw.data(), 1700000000.0 + f / 30.0, 2000000u * (f + 1u), err)) << err;
  }
  ASSERT_TRUE(w.close(err)) << err;
}

// Every line of the replays of the seven real frames and of the garbage dump parses with nlohmann-json.
TEST_F(Cli, EveryJsonLineOfTheRealAndGarbageReplaysParses) {
  std::vector<fs::path> dumps;
  for (const auto& e : fs::directory_iterator(KP_REAL_KINECT_DIR))
    if (e.is_directory()) dumps.push_back(e.path());
  ASSERT_EQ(dumps.size(), 7u);
  write_garbage_dump(dir_ / "garbage");
  dumps.push_back(dir_ / "garbage");
  std::size_t lines = 0, errors = 0;
  for (const fs::path& d : dumps) {
    const fs::path out = dir_ / "out.jsonl";
    const Result r = run("replay " + d.string() + " --debug --out " + out.string());
    EXPECT_TRUE(r.status == 0 || r.status == 1) << r.output;
    std::istringstream in(slurp(out));
    for (std::string line; std::getline(in, line); ++lines) {
      nlohmann::json j;
      ASSERT_NO_THROW(j = nlohmann::json::parse(line)) << d << ": " << line.substr(0, 300);
      ASSERT_TRUE(j.contains("frame") && j.contains("detections")) << line.substr(0, 300);
      errors += j.contains("error") ? 1 : 0;
    }
  }
  EXPECT_EQ(lines, 7u + 4u);
  EXPECT_EQ(errors, 1u);  // the frame with values above 2047
}

// A set's calibration dump (the same simulated Kinect, off its nominal constants, on 12 pawns at known
// spots): calibrate finds the device's offset, scale and focal length and writes a [device] section the
// config loader takes; a dump of nothing known is refused with a reason.
TEST_F(Cli, CalibrateFitsTheSimulatedDevicesConstants) {
  const fs::path set = dir_ / "pawns";
  ASSERT_EQ(
      run_dev("simulate --scene-set paper-pawns --seed 2 --constellations 1 --frames 2 --out " + set.string())
          .status,
      0);
  const fs::path cal = dir_ / "device.toml";
  const Result r = run("calibrate " + (set / "c0" / "calibration").string() + " --out " + cal.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("24 detections matched to the 12 known elements"), std::string::npos) << r.output;
  const std::string whole = slurp(set / "c0" / "truth.toml"), fitted = slurp(cal);
  const std::string truth = whole.substr(whole.find("\n[device]"));  // the true constants, not the nominal
  auto value = [](const std::string& text, const std::string& key) {
    const std::size_t at = text.find("\n" + key + " = ");
    return at == std::string::npos ? 0.0 : std::stod(text.substr(at + key.size() + 4));
  };
  EXPECT_NEAR(value(fitted, "depth_offset_raw"), value(truth, "depth_offset_raw"), 0.6) << fitted << truth;
  EXPECT_NEAR(value(fitted, "depth_scale_cm") / value(truth, "depth_scale_cm"), 1.0, 0.003)
      << fitted << truth;
  EXPECT_NEAR(value(fitted, "focal_px") / value(truth, "focal_px"), 1.0, 0.003) << fitted << truth;
  EXPECT_EQ(run("config --check " + cal.string()).status, 0);
  // the demo dump has no pawns at the spots of this truth file: nothing to fit
  const Result bad = run("calibrate " + (dir_ / "demo").string() + " --known " +
                         (set / "c0" / "calibration" / "truth.toml").string());
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("calibration failed"), std::string::npos) << bad.output;
}

// calibrate --mount on the demo dump (rendered from the paper's mount, 14.5 deg down, 255 mm high): exactly
// the five JSON keys, within the targets of the true mount; a frame without floor is refused with exit 1.
TEST_F(Cli, CalibrateMountFindsTheDemosMountAndRefusesAFrameWithoutFloor) {
  const Result r = run("calibrate " + (dir_ / "demo").string() + " --mount --json --log-level warn");
  ASSERT_EQ(r.status, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items()) keys.push_back(key);
  EXPECT_EQ(keys, (std::vector<std::string>{"frames", "height_mm", "pitch_deg", "plane_rms_mm", "roll_deg"}));
  EXPECT_NEAR(j["pitch_deg"].get<double>(), 14.5, 0.3);
  EXPECT_NEAR(j["roll_deg"].get<double>(), 0.0, 0.3);
  EXPECT_NEAR(j["height_mm"].get<double>(), 255.0, 8.0);
  const std::string index = slurp(dir_ / "demo" / "INDEX.txt");
  int depth_lines = 0;
  for (std::size_t at = index.find("d-"); at != std::string::npos; at = index.find("\nd-", at + 1))
    ++depth_lines;
  EXPECT_EQ(j["frames"].get<int>(), depth_lines);
  const fs::path out = dir_ / "mount.toml";
  const Result section = run("calibrate " + (dir_ / "demo").string() + " --mount --out " + out.string());
  ASSERT_EQ(section.status, 0) << section.output;
  EXPECT_NE(section.output.find("the accelerometer's pitch: 14.5"), std::string::npos) << section.output;
  EXPECT_EQ(run("config --check " + out.string()).status, 0);
  const Result ceiling = run("calibrate " + std::string(KP_REAL_KINECT_DIR) + "/goodies-ceiling --mount");
  EXPECT_EQ(ceiling.status, 1) << ceiling.output;
  EXPECT_NE(ceiling.output.find("too little floor seen"), std::string::npos) << ceiling.output;
  EXPECT_EQ(run("calibrate " + (dir_ / "demo").string() + " --json").status, 2);
}

TEST(CliConfig, PrintsTheDocumentedDefaults) {
  const Result r = run("config");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.output.find("pitch_deg = 14.5"), std::string::npos);
  EXPECT_NE(r.output.find("[classify]"), std::string::npos);
}

// station calibrate on the simulated station (exact landmark pixels): the pose within 5 mm and 0.2 degree
// of the truth and a residual per landmark; too few landmarks, a pixel outside the image and a missing file
// are refused with a message.
TEST_F(Cli, StationCalibrateGivesThePoseAndEachLandmarksResidual) {
  const fs::path st = dir_ / "station";
  ASSERT_EQ(run_dev("simulate --scene-set station --frames 3 --out " + st.string()).status, 0);
  const std::string marks = (st / "landmarks.toml").string();
  const Result r = run("station calibrate " + st.string() + " --landmarks " + marks + " --json");
  ASSERT_EQ(r.status, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_NEAR(j["x_mm"].get<double>(), -200.0, 5.0);
  EXPECT_NEAR(j["y_mm"].get<double>(), -200.0, 5.0);
  EXPECT_NEAR(j["height_mm"].get<double>(), 1500.0, 5.0);
  EXPECT_NEAR(j["pitch_deg"].get<double>(), 30.0, 0.2);
  EXPECT_NEAR(j["roll_deg"].get<double>(), 0.0, 0.2);
  EXPECT_NEAR(j["yaw_deg"].get<double>(), 36.0, 0.2);
  EXPECT_TRUE(j["floor_refined"].get<bool>());
  ASSERT_GE(j["landmarks"].size(), 8u);
  for (const auto& l : j["landmarks"]) {
    EXPECT_LT(l["residual_mm"].get<double>(), 40.0);
    EXPECT_FALSE(l["rejected"].get<bool>());
  }
  const Result text = run("station calibrate " + st.string() + " --landmarks " + marks);
  ASSERT_EQ(text.status, 0) << text.output;
  const std::size_t yaw = text.output.find("\nyaw_deg = ");
  ASSERT_NE(yaw, std::string::npos) << text.output;
  EXPECT_NEAR(std::stod(text.output.substr(yaw + 11)), 36.0, 0.2) << text.output;
  EXPECT_EQ(count(text.output, ")  ("), j["landmarks"].size()) << text.output;  // a line per landmark
  // three landmarks are too few; a pixel outside the image; no file
  std::string three = slurp(marks);
  std::size_t at = 0;
  for (int k = 0; k < 4; ++k) at = three.find("[[landmark]]", at + 1);
  three.resize(at);
  std::ofstream(dir_ / "three.toml") << three;
  const Result few =
      run("station calibrate " + st.string() + " --landmarks " + (dir_ / "three.toml").string());
  EXPECT_EQ(few.status, 1) << few.output;
  EXPECT_NE(few.output.find("at least 4 landmarks"), std::string::npos) << few.output;
  std::ofstream(dir_ / "outside.toml") << "[[landmark]]\nu_px = 700\nv_px = 10\nx_mm = 0\ny_mm = 0\n";
  const Result outside =
      run("station calibrate " + st.string() + " --landmarks " + (dir_ / "outside.toml").string());
  EXPECT_EQ(outside.status, 2) << outside.output;
  EXPECT_NE(outside.output.find("landmark 1: pixel (700, 10) outside the 640 x 480 image"), std::string::npos)
      << outside.output;
  const Result none =
      run("station calibrate " + st.string() + " --landmarks " + (dir_ / "none.toml").string());
  EXPECT_EQ(none.status, 2) << none.output;
}

// A simulated station (kp::station_scene: a box robot at (1300, 1200), a cylinder at (2000, 600)), 6 frames,
// calibrated from its landmarks by `station calibrate --out` into dir/station.toml; false on a failure.
bool make_station(const fs::path& dir, fs::path& dump, fs::path& cfg) {
  dump = dir / "station";
  cfg = dir / "station.toml";
  return run_dev("simulate --scene-set station --frames 6 --out " + dump.string()).status == 0 &&
         run("station calibrate " + dump.string() + " --landmarks " + (dump / "landmarks.toml").string() +
             " --out " + cfg.string())
                 .status == 0;
}

// The robots of a station's JSON Lines, each frame's nearest to the truth: every frame has both, within 50
// mm.
void expect_station_robots(const std::string& jsonl, int frames) {
  const std::vector<std::pair<double, double>> truth = {{1300.0, 1200.0}, {2000.0, 600.0}};
  std::istringstream lines(jsonl);
  int n = 0;
  for (std::string line; std::getline(lines, line); ++n) {
    const nlohmann::json j = nlohmann::json::parse(line);
    ASSERT_EQ(j["robots"].size(), 2u) << line;
    for (const auto& robot : j["robots"]) {
      double best = 1e9;
      for (const auto& [x, y] : truth)
        best = std::min(best, std::hypot(robot["x_mm"].get<double>() - x, robot["y_mm"].get<double>() - y));
      EXPECT_LT(best, 50.0) << line;  // measured: 6-25 mm
      EXPECT_GE(robot["track_id"].get<int>(), 1);
    }
  }
  EXPECT_EQ(n, frames);
}

// The station's replay: the [station] section that `station calibrate --out` writes puts the robots where
// they are, as JSON Lines and as CSV.
TEST_F(Cli, TheStationReplayFindsTheRobotsWhereTheyAreAndWritesJsonLinesAndCsv) {
  fs::path st, cfg;
  ASSERT_TRUE(make_station(dir_, st, cfg));
  ASSERT_EQ(run("config --check " + cfg.string()).status, 0) << slurp(cfg);
  const fs::path jl = dir_ / "robots.jsonl", csv = dir_ / "robots.csv";
  const Result r = run("replay --station " + st.string() + " --config " + cfg.string() + " --out " +
                       jl.string() + " --csv " + csv.string());
  ASSERT_EQ(r.status, 0) << r.output;
  expect_station_robots(slurp(jl), 6);
  const std::string c = slurp(csv);
  EXPECT_EQ(c.rfind("device_timestamp,track_id,x_mm,y_mm,vx,vy,time_s\n", 0), 0u) << c;
  EXPECT_EQ(count(c, "\n"), 1u + 6u * 2u) << c;
  // --csv belongs to the station mode; the station's place excludes a pose
  EXPECT_EQ(run("replay " + st.string() + " --csv " + csv.string()).status, 2);
  EXPECT_EQ(run("replay --station " + st.string() + " --pose 0,0,0").status, 2);
}

// The station live, through libfreenect's fakenect: the same robots as the replay.
TEST_F(Cli, RunAsTheStationUnderFakenectGivesTheSameRobots) {
  fs::path st, cfg;
  ASSERT_TRUE(make_station(dir_, st, cfg));
  const fs::path live = dir_ / "live.jsonl", live_csv = dir_ / "live.csv";
  const std::string env = "FAKENECT_PATH=" + st.string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result l = run(
      "station --config " + cfg.string() + " --out " + live.string() + " --csv " + live_csv.string(), env);
  ASSERT_EQ(l.status, 0) << l.output;
  EXPECT_NE(l.output.find("station at ("), std::string::npos) << l.output;
  expect_station_robots(slurp(live), 6);
  EXPECT_EQ(count(slurp(live_csv), "\n"), 1u + 6u * 2u);
}

// The station bench: robots driving among people, each station calibrated from its own landmarks (pixels off
// by up to 2 px). Seed 4 is none of the sets the station was tuned or measured on (1, 2; 3 held out).
TEST_F(Cli, TheStationBenchFindsEveryRobotAndNoPerson) {
  const fs::path set = dir_ / "station-robots";
  ASSERT_EQ(run_dev("simulate --scene-set station-robots --seed 4 --constellations 1 --frames 30 --out " +
                    set.string())
                .status,
            0);
  const fs::path json = dir_ / "station.json";
  const Result b = run_dev("bench " + set.string() + " --json " + json.string());
  ASSERT_EQ(b.status, 0) << b.output;
  const nlohmann::json s = nlohmann::json::parse(slurp(json))["sets"][0];
  ASSERT_FALSE(s["station"].is_null()) << b.output;
  EXPECT_EQ(s["station"]["calibrated"], 1) << b.output;
  EXPECT_GE(s["station"]["all_found_share"].get<double>(), 0.95) << b.output;  // measured: 100 %
  EXPECT_LE(s["tracking"]["position_error"]["median_mm"].get<double>(), 40.0) << b.output;
  EXPECT_EQ(s["debris"]["person"]["as_obstacle"], 0) << b.output;  // no person reported as a robot
  EXPECT_EQ(s["false_positives"], 0) << b.output;
}

// The names in a dump's INDEX.txt that start with prefix ("d-", "a-").
std::vector<std::string> index_files(const fs::path& dump, const std::string& prefix) {
  std::vector<std::string> out;
  std::istringstream in(slurp(dump / "INDEX.txt"));
  for (std::string l; std::getline(in, l);)
    if (l.rfind(prefix, 0) == 0) out.push_back(l);
  return out;
}

// record through libfreenect's fakenect: the dump it writes holds exactly the depth frames and accelerometer
// samples fakenect delivered, in order, and replays.
TEST_F(Cli, RecordUnderFakenectWritesTheFramesItWasGiven) {
  const fs::path rec = dir_ / "rec";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("record " + rec.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("recorded 4 frames to"), std::string::npos) << r.output;
  const std::vector<std::string> src = index_files(dir_ / "demo", "d-"), got = index_files(rec, "d-");
  ASSERT_EQ(got.size(), src.size());
  for (std::size_t k = 0; k < src.size(); ++k) {
    EXPECT_EQ(slurp(rec / got[k]), slurp(dir_ / "demo" / src[k])) << got[k];  // header and pixels
    // the device timestamp is the file name's last field
    EXPECT_EQ(got[k].substr(got[k].rfind('-')), src[k].substr(src[k].rfind('-')));
  }
  const std::vector<std::string> src_a = index_files(dir_ / "demo", "a-"), got_a = index_files(rec, "a-");
  ASSERT_EQ(got_a.size(), src_a.size());
  for (std::size_t k = 0; k < src_a.size(); ++k)  // the three axes (the motor's tilt is not recorded)
    EXPECT_EQ(slurp(rec / got_a[k]).substr(0, 6), slurp(dir_ / "demo" / src_a[k]).substr(0, 6)) << got_a[k];
  EXPECT_EQ(run("replay " + rec.string() + " --out " + (dir_ / "rec.jsonl").string()).status, 0);
  // --frames stops early; a used directory is refused before anything is opened
  const Result two = run("record " + (dir_ / "two").string() + " --frames 2", env);
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_EQ(index_files(dir_ / "two", "d-").size(), 2u);
  const Result used = run("record " + rec.string(), env);
  EXPECT_EQ(used.status, 2) << used.output;
  EXPECT_NE(used.output.find("exists and is not an empty directory"), std::string::npos) << used.output;
}

// SIGTERM in the middle of a recording (sent once five frames are on the disk, however fast the build runs):
// the recorder writes what it holds and the dump is valid.
TEST_F(Cli, RecordStoppedBySigtermLeavesAValidDump) {
  const fs::path src = dir_ / "long", rec = dir_ / "rec";
  ASSERT_EQ(run_dev("simulate --scene-set demo --frames 60 --out " + src.string()).status, 0);
  const std::string record = "FAKENECT_PATH=" + src.string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR " " +
                             std::string(KP_BINARY) + " record " + rec.string();
  const std::string index = (rec / "INDEX.txt").string();
  const std::string script =
      "( " + record + " & p=$!; for i in $(seq 400); do n=$(grep -c \"^d-\" " + index +
      " 2>/dev/null || true); [ \"${n:-0}\" -ge 5 ] && break; sleep 0.05; done; kill -TERM $p; "
      "wait $p )";
  const Result r = run_binary("", "bash -c '" + script + "'", "");
  ASSERT_EQ(r.status, 0) << r.output;  // fakenect plays at 30 Hz: the stop comes long before its 60 frames
  const std::size_t frames = index_files(rec, "d-").size();
  EXPECT_GE(frames, 5u) << r.output;
  EXPECT_LT(frames, 60u) << r.output;
  EXPECT_NE(r.output.find("recorded " + std::to_string(frames) + " frames"), std::string::npos) << r.output;
  const Result replay = run("replay " + rec.string() + " --out " + (dir_ / "rec.jsonl").string());
  ASSERT_EQ(replay.status, 0) << replay.output;
  EXPECT_EQ(count(slurp(dir_ / "rec.jsonl"), "\n"), frames);
}

// run --record: the match recorded while the firmware works. The dump holds the frames the loop processed,
// byte for byte, and its replay finds what the run found.
TEST_F(Cli, RunWithRecordSavesTheFramesItProcessedAndTheirReplayAgrees) {
  const fs::path rec = dir_ / "match", out = dir_ / "run.jsonl", again = dir_ / "replay.jsonl";
  const std::string env = "FAKENECT_PATH=" + (dir_ / "demo").string() + " LD_LIBRARY_PATH=" KP_FAKENECT_DIR;
  const Result r = run("run --pose 1500,150,90 --out " + out.string() + " --record " + rec.string(), env);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("--record: 4 frames recorded (0 dropped"), std::string::npos) << r.output;
  const std::vector<std::string> src = index_files(dir_ / "demo", "d-"), got = index_files(rec, "d-");
  ASSERT_EQ(got.size(), src.size());
  for (std::size_t k = 0; k < src.size(); ++k) EXPECT_EQ(slurp(rec / got[k]), slurp(dir_ / "demo" / src[k]));
  EXPECT_TRUE(fs::exists(rec / "can-in.log"));  // empty: no bus in this run
  ASSERT_EQ(run("replay " + rec.string() + " --pose 1500,150,90 --out " + again.string()).status, 0);
  std::istringstream a(slurp(out)), b(slurp(again));
  std::string la, lb;
  int n = 0;
  for (; std::getline(a, la) && std::getline(b, lb); ++n)
    EXPECT_EQ(nlohmann::json::parse(la)["detections"], nlohmann::json::parse(lb)["detections"]) << n;
  EXPECT_EQ(n, 4);
  const Result used = run("run --pose 1500,150,90 --record " + rec.string(), env);
  EXPECT_EQ(used.status, 2) << used.output;
}

// replay --report: five pictures per pictured frame, and an index.html that shows every one of them and
// needs nothing from outside (no script, no outside address).
TEST_F(Cli, ReplayReportWritesThePicturesAndAnOfflinePage) {
  const fs::path rep = dir_ / "report";
  const Result r = run("replay " + (dir_ / "demo").string() + " --pose 1500,150,90 --out " +
                       (dir_ / "r.jsonl").string() + " --report " + rep.string() + " --report-every 2");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string page = slurp(rep / "index.html");
  EXPECT_EQ(page.find("<script"), std::string::npos);
  EXPECT_EQ(page.find("http"), std::string::npos);
  std::size_t images = 0;
  for (std::size_t at = page.find("<img src=\""); at != std::string::npos;
       at = page.find("<img src=\"", at + 1)) {
    const std::size_t from = at + 10, to = page.find('"', from);
    const std::string name = page.substr(from, to - from);
    EXPECT_TRUE(fs::exists(rep / name)) << name;
    EXPECT_EQ(slurp(rep / name).substr(1, 3), "PNG") << name;
    ++images;
  }
  EXPECT_EQ(images, 2u * 5u);  // frames 0 and 2 of 4
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(rep)) files += e.path().extension() == ".png" ? 1 : 0;
  EXPECT_EQ(files, images);
  EXPECT_NE(page.find("<td>king_on_pawn</td>"), std::string::npos);  // the detections' table
  // an unwritable report directory is an argument error
  std::ofstream(dir_ / "file") << "x";
  EXPECT_EQ(
      run("replay " + (dir_ / "demo").string() + " --report " + (dir_ / "file" / "sub").string()).status, 2);
}

}  // namespace
