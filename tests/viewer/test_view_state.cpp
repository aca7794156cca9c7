// The viewer's fold of LCM messages into what the page draws (tools/viewer/view_state.h), without
// a server or a browser: which message changes what, what a malformed one does, when the state
// is stale, and the RPY goal's quaternion against Eigen's rotation composition.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>

#include "recording.h"
#include "view_state.h"

namespace torquelab::viewer {
namespace {

template <typename T>
std::vector<uint8_t> bytes(const T& m) {
  std::vector<uint8_t> b(m.getEncodedSize());
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}
template <typename T>
void feed(ViewState& s, const std::string& ch, const T& m, int64_t now) {
  const auto b = bytes(m);
  fold(s, ch, b.data(), static_cast<int64_t>(b.size()), now);
}

joint_state_t state(int64_t seq, double q0) {
  joint_state_t js{};
  js.seq = seq;
  js.num_joints = 2;
  js.position = {q0, -q0};
  js.velocity = js.torque_measured = js.torque_applied = {0, 0};
  return js;
}

TEST(ViewState, NewestJointStateWinsAndAMalformedOneChangesNothingButItsCounter) {
  ViewState s;
  feed(s, "ARM_JOINT_STATE", state(1, 0.1), 1000);
  feed(s, "ARM_JOINT_STATE", state(2, 0.2), 2000);
  const auto good = bytes(state(3, 0.3));
  fold(s, "ARM_JOINT_STATE", good.data(), static_cast<int64_t>(good.size()) - 3, 3000);  // truncated
  const uint8_t junk[4] = {9, 9, 9, 9};
  fold(s, "ARM_FT", junk, 4, 3000);
  ASSERT_TRUE(s.joint_state);
  EXPECT_EQ(s.joint_state->seq, 2);
  EXPECT_EQ(s.malformed["ARM_JOINT_STATE"], 1);
  EXPECT_EQ(s.malformed["ARM_FT"], 1);
  EXPECT_EQ(s.received["ARM_JOINT_STATE"], 3);
  EXPECT_NE(s.last_error.find("ARM_FT: 4 bytes"), std::string::npos) << s.last_error;
  EXPECT_NE(s.last_error.find("wrench_t"), std::string::npos) << s.last_error;
  EXPECT_FALSE(fold(s, "OTHER_JOINT_STATE", good.data(), static_cast<int64_t>(good.size()), 3000));
  const auto f = to_frame(s, 2500, 1'000'000);
  EXPECT_EQ(f["input"]["malformed_total"], 2);
  EXPECT_DOUBLE_EQ(double(f["joint_state"]["position"][1]), -0.2);
}

TEST(ViewState, NoStateBeforeTheFirstAndAfterTheStaleTime) {
  ViewState s;
  EXPECT_TRUE(bool(to_frame(s, 5000, 1000)["no_state"]));
  EXPECT_LT(double(to_frame(s, 5000, 1000)["state_age_s"]), 0);
  feed(s, "ARM_JOINT_STATE", state(1, 0.1), 10'000);
  EXPECT_FALSE(bool(to_frame(s, 10'999, 1000)["no_state"]));
  EXPECT_TRUE(bool(to_frame(s, 11'001, 1000)["no_state"]));
}

TEST(ViewState, PoseGoalShownUntilAJointGoalARefusalOrHold) {
  ViewState s;
  setpoint_t sp{};
  sp.request_id = 7;
  sp.kind = setpoint_t::POSE;
  sp.values = {0.5, 0.1, 0.2, 2, 0, 0, 0};  // not unit: normalised
  sp.num_values = 7;
  feed(s, "ARM_SETPOINT", sp, 1);
  ASSERT_TRUE(s.goal);
  EXPECT_DOUBLE_EQ(s.goal->quat_wxyz[0], 1.0);
  supervisor_status_t st{};
  st.active = "computed_torque";
  st.request_id = 7;
  st.request_ok = true;
  feed(s, "ARM_SUPERVISOR_STATUS", st, 2);
  EXPECT_TRUE(s.goal);
  st.request_ok = false;  // refused
  feed(s, "ARM_SUPERVISOR_STATUS", st, 3);
  EXPECT_FALSE(s.goal);

  feed(s, "ARM_SETPOINT", sp, 4);
  st.request_ok = true;
  st.active = "hold";
  st.fallback_reason = "exception in computed_torque";
  feed(s, "ARM_SUPERVISOR_STATUS", st, 5);
  EXPECT_FALSE(s.goal);
  st.fallback_reason.clear();
  feed(s, "ARM_SUPERVISOR_STATUS", st, 6);
  EXPECT_EQ(s.last_fallback, "exception in computed_torque");  // kept after the status cleared it
  EXPECT_EQ(s.last_fallback_at_us, 5);

  st.active = "computed_torque";
  feed(s, "ARM_SUPERVISOR_STATUS", st, 7);
  feed(s, "ARM_SETPOINT", sp, 8);
  setpoint_t j{};
  j.kind = setpoint_t::JOINT;
  j.values = {0, 0};
  j.num_values = 2;
  feed(s, "ARM_SETPOINT", j, 9);
  EXPECT_FALSE(s.goal);
}

TEST(ViewState, RpyGoalQuaternionIsRzRyRx) {
  for (const auto& rpy :
       {Eigen::Vector3d(0, 3.141592653589793, 0), Eigen::Vector3d(0.3, -0.7, 2.1), Eigen::Vector3d(-1.2, 0.4, -2.9)}) {
    double q[4];
    rpy_to_quat(rpy[0], rpy[1], rpy[2], q);
    const Eigen::Matrix3d expected =
        (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Eigen::Matrix3d got = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
    EXPECT_LT((got - expected).norm(), 1e-12) << rpy.transpose();
  }
}

TEST(ViewState, HalRestartIsCounted) {
  ViewState s;
  hal_status_t h{};
  h.instance = 11;
  feed(s, "ARM_HAL_STATUS", h, 1);
  feed(s, "ARM_HAL_STATUS", h, 2);
  h.instance = 12;
  feed(s, "ARM_HAL_STATUS", h, 3);
  EXPECT_EQ(s.hal_restarts, 1);
}

// A recording written here with LCM's own writer: 50,000 joint states (past two checkpoints), the
// HAL restarting (its clock back to 0) after 30,000, a status before the first state.
TEST(Recording, SeekForwardAndBackOnTheHalClockAcrossCheckpointsAndARestart) {
  const std::string path = "/tmp/torquelab-test-recording-" + std::to_string(::getpid()) + ".lcmlog";
  {
    lcm::LogFile log(path, "w");
    ASSERT_TRUE(log.good());
    auto write = [&](const std::string& ch, const std::vector<uint8_t>& b, int64_t ts) {
      lcm::LogEvent e{};
      e.timestamp = ts;
      e.channel = ch;
      e.datalen = static_cast<int32_t>(b.size());
      e.data = const_cast<uint8_t*>(b.data());
      ASSERT_EQ(log.writeEvent(&e), 0);
    };
    hal_status_t h{};
    h.instance = 1;
    h.robot = "planar2";
    write("ARM_HAL_STATUS", bytes(h), 1'000'000);
    for (int i = 0; i < 50000; ++i) {
      joint_state_t js = state(i, i * 1e-5);
      js.utime = (i < 30000 ? i : i - 30000) * 1000;  // restart at i = 30000
      write("ARM_JOINT_STATE", bytes(js), 1'000'000 + i * 10);
      if (i == 100) write("OTHER_CHANNEL", bytes(js), 1'000'000 + i * 10);
    }
  }
  Recording rec(path, "ARM");
  std::remove(path.c_str());
  EXPECT_EQ(rec.robot(), "planar2");
  EXPECT_EQ(rec.num_events(), 50001u);
  // 0 … 29.999 s, then 1 ms later the restarted HAL's 0 … 19.999 s.
  EXPECT_NEAR(rec.duration_s(), 29.999 + 0.001 + 19.999, 1e-9);
  auto seq_at = [&](double t) { return rec.seek(t).joint_state->seq; };
  for (double t : {49.0, 0.0, 12.3456, 45.5, 29.9995, 30.0, 31.0, 0.0015, 49.999, 25.0}) {
    // The last state at or before t on the axis: i ≤ 29999 at t·1000 ms, after it at 30000 + (t − 30)·1000.
    const int64_t ms = std::llround(std::floor(t * 1000 + 1e-9));
    const int64_t expected = ms < 30000 ? ms : 30000 + (ms - 30000);
    EXPECT_EQ(seq_at(t), std::min<int64_t>(expected, 49999)) << "t = " << t;
  }
  EXPECT_EQ(rec.seek(-5).joint_state->seq, 0);
  EXPECT_EQ(rec.seek(1e9).joint_state->seq, 49999);
  EXPECT_EQ(rec.seek(10).received.at("ARM_JOINT_STATE"), 10001);  // folded from a checkpoint or the start: same counts
}

TEST(Recording, RefusesWhatIsNoRecording) {
  const std::string path = "/tmp/torquelab-test-notalog-" + std::to_string(::getpid());
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("hello, not a log", f);
  std::fclose(f);
  try {
    Recording rec(path, "ARM");
    ADD_FAILURE() << "accepted a text file";
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("not an LCM log"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
  EXPECT_THROW(Recording("/nonexistent/run.lcmlog", "ARM"), RecordingError);
}

}  // namespace
}  // namespace torquelab::viewer
