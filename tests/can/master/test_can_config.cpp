// can.yaml: the example file loads, passes the master's checks (bus budget included), and
// every bad key or value is rejected with a message naming it.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <unistd.h>

#include "hal/can/master/can_config.h"

namespace torquelab::can::master {
namespace {

const std::string kExample = std::string(TORQUELAB_SOURCE_DIR) + "/tests/can/master/data/can.yaml";

TEST(CanConfig, ExampleLoads) {
  const CanBackendConfig c = load_can_config(kExample);
  EXPECT_DOUBLE_EQ(c.cycle_hz, 1000);
  ASSERT_EQ(c.buses.size(), 4u);
  EXPECT_EQ(c.buses[1].name, "can1");
  EXPECT_EQ(c.buses[1].bitrate_bps, 1'000'000);
  ASSERT_EQ(c.joints.size(), 7u);
  EXPECT_EQ(c.joints[5].name, "iiwa_joint_6");
  EXPECT_EQ(c.joints[5].node, 4);
  EXPECT_EQ(c.joints[5].max_torque_permille, 3000);
  EXPECT_DOUBLE_EQ(c.joints[5].efficiency, 0.9);
  EXPECT_EQ(c.joints[6].position_offset_inc, -1200);
  ASSERT_TRUE(c.ft.has_value());
  EXPECT_EQ(c.ft->base_id, 0x68);
  const CanMasterConfig m = to_master_config(c);
  EXPECT_EQ(m.cycle_ns, 1'000'000);
  EXPECT_EQ(m.drives[3].bus, 1);
  EXPECT_EQ(m.ft->bus, 3);
  EXPECT_TRUE(check_master_config(m).empty());
}

std::string error_of(const std::string& yaml) {
  const std::string path = ::testing::TempDir() + "can_" + std::to_string(::getpid()) + ".yaml";
  std::ofstream(path) << yaml;
  try {
    load_can_config(path);
  } catch (const CanConfigError& e) {
    return e.what();
  }
  return "no error";
}

const char* kBase = R"(cycle_hz: 1000
buses: [{name: can0, kind: hub}]
)";

TEST(CanConfig, ErrorsNameTheKeyAndTheValue) {
  std::string e =
      error_of(std::string(kBase) +
               "joints: [{name: j1, bus: can0, node: 200, encoder_counts_per_rev: 4096, rated_torque_mNm: 640}]");
  EXPECT_NE(e.find("key 'joints[0].node' = 200: expected 1..127"), std::string::npos) << e;
  e = error_of(std::string(kBase) +
               "joints: [{name: j1, bus: can9, node: 2, encoder_counts_per_rev: 4096, rated_torque_mNm: 640}]");
  EXPECT_NE(e.find("key 'joints[0].bus' = can9: expected one of buses[].name"), std::string::npos) << e;
  e = error_of(std::string(kBase) +
               "joints: [{name: j1, bus: can0, nod: 2, encoder_counts_per_rev: 4096, rated_torque_mNm: 640}]");
  EXPECT_NE(e.find("key 'joints[0].nod' is not known"), std::string::npos) << e;
  e = error_of(std::string(kBase) +
               "joints: [{name: j1, bus: can0, node: two, encoder_counts_per_rev: 4096, rated_torque_mNm: 640}]");
  EXPECT_NE(e.find("key 'joints[0].node' = 'two': expected a node-id 1..127"), std::string::npos) << e;
  e = error_of(std::string(kBase) + "joints: [{name: j1, bus: can0, node: 2, rated_torque_mNm: 640}]");
  EXPECT_NE(e.find("key 'joints[0].encoder_counts_per_rev' is missing"), std::string::npos) << e;
  e = error_of("cycle_hz: 1000\nbuses: [{name: can0, kind: pcan}]\njoints: []\n");
  EXPECT_NE(e.find("key 'buses[0].kind' = pcan: expected socketcan | hub"), std::string::npos) << e;
  e = error_of(std::string(kBase) + "velocity_estimate: kalman\n");
  EXPECT_NE(e.find("key 'velocity_estimate' = kalman: expected backward_difference | second_order | tracking_observer"),
            std::string::npos)
      << e;
  e = error_of(std::string(kBase) + "velocity_estimate: tracking_observer\nvelocity_observer_hz: 600\n");
  EXPECT_NE(e.find("key 'velocity_observer_hz' = 600: expected > 0 and below half of cycle_hz"), std::string::npos)
      << e;
  e = error_of(std::string(kBase) +
               "joints: [{name: j1, bus: can0, node: 2, encoder_counts_per_rev: 4096, rated_torque_mNm: 640, "
               "velocity_observer_hz: -1}]");
  EXPECT_NE(e.find("key 'joints[0].velocity_observer_hz' = -1: expected > 0 and below half of cycle_hz"),
            std::string::npos)
      << e;
  e = error_of("cycle_hz: -5\n");
  EXPECT_NE(e.find("key 'cycle_hz' = -5: expected > 0"), std::string::npos) << e;
  EXPECT_NE(e.find(".yaml: "), std::string::npos) << e;  // names the file
}

// A key that is not a plain name (a list, a map, a null) is a CanConfigError naming where, not
// yaml-cpp's bad conversion escaping load_can_config (found by tests/fuzz/fuzz_can_yaml).
TEST(CanConfig, AKeyThatIsNotAPlainNameIsRefusedNamingWhere) {
  std::string e = error_of(std::string(kBase) + "joints: [{name: j1, [bus]: can0, node: 2}]\n");
  EXPECT_NE(e.find("key 'joints[0]' has a key that is not a plain name"), std::string::npos) << e;
  e = error_of(std::string(kBase) + "? {a: 1}\n: 2\n");
  EXPECT_NE(e.find("has a key that is not a plain name"), std::string::npos) << e;
}

}  // namespace
}  // namespace torquelab::can::master
