// AtiFtSensor on the §10 decode vectors, and routed by CanMaster on a bus of its own.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "can/canopen/frame_text.h"
#include "can/master/fake_cst_node.h"
#include "can/port/port_test_support.h"
#include "hal/can/master/ati_ft_sensor.h"
#include "hal/can/master/can_backend.h"
#include "hal/can/port/hub.h"

namespace torquelab::can::master {
namespace {

using canopen::test::parse_frame;

// §10: 680#00000123FFFE03E8 → status 0, SG0 291, SG2 −2, SG4 1000; 681#FB2E00007FFF → SG1 −1234,
// SG3 0, SG5 32767. With M = identity and 1 count per unit the wrench is the gauges in order.
TEST(AtiFtSensor, GoldenSampleTareAndStatus) {
  AtiFtSensor s(AtiFtConfig{});
  EXPECT_EQ(s.read().status, hal::FtStatus::Absent);
  EXPECT_FRAME(s.request_frame(), "680#");
  EXPECT_FALSE(s.on_frame(parse_frame("680#00000123FFFE03E8")));
  EXPECT_TRUE(s.on_frame(parse_frame("681#FB2E00007FFF")));
  hal::WrenchSample w = s.read();
  EXPECT_EQ(w.status, hal::FtStatus::Ok);
  EXPECT_EQ(w.force, (std::array<double, 3>{291, -1234, -2}));
  EXPECT_EQ(w.torque, (std::array<double, 3>{0, 1000, 32767}));
  s.tare();
  w = s.read();
  EXPECT_EQ(w.force, (std::array<double, 3>{0, 0, 0}));
  EXPECT_EQ(w.torque, (std::array<double, 3>{0, 0, 0}));
  // Status bit 1 (DAC/ADC too high) is critical.
  s.request_frame();
  s.on_frame(parse_frame("680#00020123FFFE03E8"));
  s.on_frame(parse_frame("681#FB2E00007FFF"));
  EXPECT_EQ(s.read().status, hal::FtStatus::Fault);
}

TEST(AtiFtSensor, CalibrationAndCountsApply) {
  AtiFtConfig c;
  c.calibration.matrix = {};
  c.calibration.matrix[2] = {1.0f, -1.0f, 0.5f, 0.25f, -2.0f, 0.001f};  // §10 row for Fz
  c.calibration.counts_per_force = 1000;
  AtiFtSensor s(c);
  s.request_frame();
  s.on_frame(parse_frame("680#00000123FFFE03E8"));
  s.on_frame(parse_frame("681#FB2E00007FFF"));
  const double fz = (291 * 1.0 - 1234 * -1.0 - 2 * 0.5 + 0 * 0.25 + 1000 * -2.0 + 32767 * 0.001f) / 1000;
  EXPECT_NEAR(s.read().force[2], fz, 1e-9);
}

TEST(AtiFtSensor, MissingSamplesTurnStaleIntoFault) {
  AtiFtSensor s(AtiFtConfig{});
  s.request_frame();
  s.on_frame(parse_frame("680#00000123FFFE03E8"));
  s.on_frame(parse_frame("681#FB2E00007FFF"));
  for (int i = 0; i < 11; ++i) s.request_frame();  // no replies: 10 cycles tolerated, counted
  EXPECT_EQ(s.read().status, hal::FtStatus::Ok);
  EXPECT_EQ(s.fault_message(), "");
  s.request_frame();
  EXPECT_EQ(s.read().status, hal::FtStatus::Fault);
  EXPECT_NE(s.fault_message().find("no sample for 11 cycles (limit 10)"), std::string::npos) << s.fault_message();
  s.reset_fault();  // RESET: the count starts again
  EXPECT_EQ(s.read().status, hal::FtStatus::Ok);
}

// An ATI board on the hub: answers every SG request with the §10 vectors, and the bring-up's
// calibration reads with counts per unit 1 000 000 (`687#000F4240000F4240`), N and N·m
// (`688#0203`) and a diagonal matrix of 1e6 (float 0x49742400), so w = sg in N / N·m.
class HubAti {
 public:
  explicit HubAti(const std::string& bus) : port_(bus), thread_([this] { run(); }) {}
  ~HubAti() {
    stop_ = true;
    thread_.join();
  }

 private:
  void run() {
    while (!stop_) {
      ReceivedFrame rf;
      if (port_.receive(rf).has_frame()) {
        const canid_t id = rf.frame.can_id & CAN_SFF_MASK;
        if (id == 0x680 && rf.frame.len == 0) {
          port_.send(parse_frame("680#00000123FFFE03E8"));
          port_.send(parse_frame("681#FB2E00007FFF"));
        } else if (id == 0x687 && rf.frame.len == 0) {
          port_.send(parse_frame("687#000F4240000F4240"));
        } else if (id == 0x688 && rf.frame.len == 0) {
          port_.send(parse_frame("688#0203"));
        } else if (id == 0x682 && rf.frame.len == 1) {
          const int axis = rf.frame.data[0];
          for (int part = 0; part < 3; ++part) {
            std::string text = std::to_string(682 + part) + "#";
            for (int k = 0; k < 2; ++k) text += (2 * part + k == axis) ? "49742400" : "00000000";
            port_.send(parse_frame(text));
          }
        }
        continue;
      }
      pollfd p{port_.fd(), POLLIN, 0};
      ::poll(&p, 1, 1);
    }
  }
  HubPort port_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(AtiFtSensor, ServedByTheBackendOnItsOwnBus) {
  const std::string drives = test::bus_name("ftd"), ft = test::bus_name("fts");
  Hub hd(drives), hf(ft);
  hd.start();
  hf.start();
  test::HubNode node(drives, 5);
  HubAti ati(ft);
  CanBackendConfig c;
  c.rx_wait_us = 1'000'000;
  c.buses = {{drives, "hub", 1'000'000, ""}, {ft, "hub", 1'000'000, ""}};
  CanBackendConfig::Joint j;
  j.name = "j1";
  j.bus = drives;
  j.node = 5;
  j.encoder_counts_per_rev = 65536;
  j.gear_ratio = 100;
  j.rated_torque_mNm = 640;
  c.joints = {j};
  c.ft = CanBackendConfig::Ft{ft, 0x68, "tool"};
  CanBackend b(c);
  ASSERT_TRUE(test::wait_until([&] { return hd.client_count() == 2 && hf.client_count() == 2; }));
  b.bring_up(std::chrono::milliseconds(5000));
  ASSERT_NE(b.ft_sensor(), nullptr);
  EXPECT_EQ(b.ft_sensor()->frame(), "tool");
  for (int i = 0; i < 5; ++i) {
    b.read();
    b.write();
  }
  b.read();
  const hal::WrenchSample w = b.ft_sensor()->read();
  EXPECT_EQ(w.status, hal::FtStatus::Ok);
  EXPECT_EQ(w.force, (std::array<double, 3>{291, -1234, -2}));
  EXPECT_EQ(b.master().stats().ft_missing, 0u);
  b.ft_sensor()->tare();
  EXPECT_EQ(b.ft_sensor()->read().torque, (std::array<double, 3>{0, 0, 0}));
}

}  // namespace
}  // namespace torquelab::can::master
