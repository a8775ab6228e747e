// The start cord's debounce and the match clock, on injected times.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "kp/match_clock.hpp"
#include "kp/publisher.hpp"

namespace kp {
namespace {

constexpr std::int64_t kMs = 1000;

// Samples both inputs every 33 ms from t_from to t_to (us).
void hold(MatchClock& m, bool cord_in, bool blue, std::int64_t t_from, std::int64_t t_to) {
  for (std::int64_t t = t_from; t < t_to; t += 33 * kMs) m.sample(cord_in, blue, t);
}

TEST(Debounced, AGlitchShorterThanTheDebounceIsIgnored) {
  Debounced d(30 * kMs);
  EXPECT_FALSE(d.sample(true, 0));
  EXPECT_FALSE(d.known());
  EXPECT_FALSE(d.sample(true, 30 * kMs));  // the first level taken is not a change
  EXPECT_TRUE(d.known());
  EXPECT_TRUE(d.level());
  EXPECT_FALSE(d.sample(false, 40 * kMs));  // 20 ms low
  EXPECT_FALSE(d.sample(true, 60 * kMs));
  EXPECT_FALSE(d.sample(true, 200 * kMs));
  EXPECT_TRUE(d.level());
  EXPECT_FALSE(d.sample(false, 300 * kMs));
  EXPECT_TRUE(d.sample(false, 330 * kMs));
  EXPECT_FALSE(d.level());
  EXPECT_EQ(d.since_us(), 300 * kMs);  // the change, not its acceptance
}

TEST(MatchClock, APullStartsTheMatchAtThePullAndItEndsAfterItsLength) {
  MatchClock m(90.0, 30 * kMs);
  hold(m, true, true, 0, 2000 * kMs);
  EXPECT_EQ(m.at(2000 * kMs).phase, KP_CAN_MATCH_WAITING);
  EXPECT_TRUE(m.at(2000 * kMs).cord_in);
  EXPECT_EQ(m.at(2000 * kMs).colour, KP_CAN_COLOUR_BLUE);
  EXPECT_LT(m.time_s(2000 * kMs), 0.0);
  const std::int64_t pull = 2013 * kMs;
  hold(m, false, true, pull, 3000 * kMs);
  MatchInputs r = m.at(3000 * kMs);
  EXPECT_EQ(r.phase, KP_CAN_MATCH_RUNNING);
  EXPECT_FALSE(r.cord_in);
  EXPECT_NEAR(r.time_s, 0.987, 1e-9);  // from the sample that saw the pull
  // the switch moving during the match does not change the colour in use
  hold(m, false, false, 3000 * kMs, 4000 * kMs);
  EXPECT_EQ(m.team(), KP_CAN_COLOUR_BLUE);
  EXPECT_EQ(m.at(pull + 89'999 * kMs).phase, KP_CAN_MATCH_RUNNING);
  r = m.at(pull + 90'000 * kMs);
  EXPECT_EQ(r.phase, KP_CAN_MATCH_OVER);
  EXPECT_DOUBLE_EQ(r.time_s, 90.0);
  EXPECT_DOUBLE_EQ(m.at(pull + 200'000 * kMs).time_s, 90.0);
  // putting the cord back does not start another match
  hold(m, true, false, 4000 * kMs, 5000 * kMs);
  hold(m, false, false, 5000 * kMs, 6000 * kMs);
  EXPECT_NEAR(m.time_s(6000 * kMs), 3.987, 1e-9);
}

TEST(MatchClock, ACordOutAtStartDoesNotStartAMatch) {
  MatchClock m(90.0, 30 * kMs);
  hold(m, false, false, 0, 5000 * kMs);  // a restart mid-match: when it began is unknown
  EXPECT_EQ(m.at(5000 * kMs).phase, KP_CAN_MATCH_WAITING);
  EXPECT_EQ(m.team(), KP_CAN_COLOUR_RED);
  hold(m, true, false, 5000 * kMs, 6000 * kMs);  // put in, then pulled: that starts it
  hold(m, false, false, 6000 * kMs, 7000 * kMs);
  EXPECT_EQ(m.at(7000 * kMs).phase, KP_CAN_MATCH_RUNNING);
}

TEST(MatchClock, ABounceOfTheCordDoesNotStartTheMatch) {
  MatchClock m(90.0, 30 * kMs);
  hold(m, true, false, 0, 1000 * kMs);
  m.sample(false, false, 1000 * kMs);  // one sample out: 0 ms stable
  hold(m, true, false, 1033 * kMs, 2000 * kMs);
  EXPECT_EQ(m.at(2000 * kMs).phase, KP_CAN_MATCH_WAITING);
}

TEST(MatchClock, TheMatchMessageRoundsAndSaturates) {
  MatchInputs in;
  in.phase = KP_CAN_MATCH_RUNNING;
  in.cord_in = false;
  in.colour = KP_CAN_COLOUR_BLUE;
  in.time_s = 12.34;
  in.length_s = 90.0;
  kp_can_match m = match_message(in);
  EXPECT_EQ(m.match_time_100ms, 123);
  EXPECT_EQ(m.colour, KP_CAN_COLOUR_BLUE);
  EXPECT_EQ(m.match_length_s, 90);
  in.time_s = 1e9;
  in.length_s = 1e9;
  m = match_message(in);
  EXPECT_EQ(m.match_time_100ms, 65535);
  EXPECT_EQ(m.match_length_s, 255);
  kp_can_frame f;
  kp_can_encode_match(&m, 0x200, &f);
  kp_can_match back{};
  ASSERT_EQ(kp_can_decode_match(&f, 0x200, &back), KP_CAN_OK);
  EXPECT_EQ(back.phase, KP_CAN_MATCH_RUNNING);
  EXPECT_EQ(back.colour, KP_CAN_COLOUR_BLUE);
  f.data[0] = 0x03;  // phase 3 does not exist
  EXPECT_EQ(kp_can_decode_match(&f, 0x200, &back), KP_CAN_ERR_VALUE);
}

struct Lines final : LineSink {
  std::string text;
  bool line(std::string_view t) override {
    text += t;
    return true;
  }
};

TEST(MatchClock, TheJsonLineOfAFrameCarriesTheMatchTimeWithAStartCord) {
  Lines out;
  JsonLinesSink json(out, "memory");
  FramePublisher pub(CanConfig{});
  pub.add(json);
  FrameResult r;
  CanFrameInfo info;
  ASSERT_TRUE(pub.frame(r, info, 0.0, 0));  // no start cord: no match time
  info.match_time_s = 12.345;
  ASSERT_TRUE(pub.frame(r, info, 0.0, 0));
  const auto nl = out.text.find('\n');
  const auto first = nlohmann::json::parse(out.text.substr(0, nl));
  const auto second = nlohmann::json::parse(out.text.substr(nl + 1));
  EXPECT_FALSE(first.contains("match_time_s"));
  EXPECT_NEAR(second.at("match_time_s").get<double>(), 12.35, 1e-9);
  EXPECT_EQ(second.at("frame"), 1);
}

}  // namespace
}  // namespace kp
