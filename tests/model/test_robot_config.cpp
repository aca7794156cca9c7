// Bad robot descriptions are refused with a message that names what is wrong.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "model/model_fixtures.h"

namespace torquelab::testing {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class RobotConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("torquelab_cfg_" + std::to_string(getpid()) + "_" +
                                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    yaml_ = slurp(robot_yaml("iiwa14"));
    urdf_ = slurp(source_dir() / "robots/iiwa14/iiwa14.urdf");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes the (edited) yaml + urdf and returns the error message of loading them ("" = loaded).
  std::string load_error() {
    std::ofstream(dir_ / "robot.yaml") << yaml_;
    std::ofstream(dir_ / "iiwa14.urdf") << urdf_;
    try {
      load_robot(dir_ / "robot.yaml");
    } catch (const RobotConfigError& e) {
      return e.what();
    }
    return "";
  }
  void edit_yaml(const std::string& re, const std::string& with) {
    yaml_ = std::regex_replace(yaml_, std::regex(re), with);
  }
  void edit_urdf(const std::string& re, const std::string& with) {
    urdf_ = std::regex_replace(urdf_, std::regex(re), with);
  }

  std::filesystem::path dir_;
  std::string yaml_, urdf_;
};

TEST_F(RobotConfigTest, UnmodifiedCopyLoads) { EXPECT_EQ(load_error(), ""); }

TEST_F(RobotConfigTest, MissingFiles) {
  EXPECT_THROW(load_robot(dir_ / "nope.yaml"), RobotConfigError);
  edit_yaml("urdf: iiwa14.urdf", "urdf: missing.urdf");
  EXPECT_NE(load_error().find("missing.urdf' not found"), std::string::npos);
}

TEST_F(RobotConfigTest, MalformedYamlAndUrdf) {
  yaml_ = "name: [unclosed\n";
  EXPECT_NE(load_error().find("malformed YAML"), std::string::npos);
  yaml_ = slurp(robot_yaml("iiwa14"));
  urdf_ = "<robot name='x'><link name='a'></robot";
  EXPECT_NE(load_error().find("malformed URDF"), std::string::npos);
}

TEST_F(RobotConfigTest, UnknownFrame) {
  edit_yaml("tip_frame: tool_tip", "tip_frame: no_such_link");
  const std::string e = load_error();
  EXPECT_NE(e.find("frame 'no_such_link' is not a link"), std::string::npos) << e;
}

TEST_F(RobotConfigTest, NonPositiveMass) {
  edit_urdf(R"(<mass value="3.5"/>)", R"(<mass value="-1"/>)");
  const std::string e = load_error();
  EXPECT_NE(e.find("mass = -1, expected a finite value > 0"), std::string::npos) << e;
}

TEST_F(RobotConfigTest, InertiaNotPositiveDefinite) {
  edit_urdf(R"(ixx="0.033")", R"(ixx="-0.033")");
  const std::string e = load_error();
  EXPECT_NE(e.find("link 'iiwa_link_1': inertia is not positive definite"), std::string::npos) << e;
}

TEST_F(RobotConfigTest, InertiaViolatingTriangleInequality) {
  edit_urdf(R"(ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123")",
            R"(ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.5")");
  EXPECT_NE(load_error().find("triangle inequality"), std::string::npos);
}

TEST_F(RobotConfigTest, JointCountMismatch) {
  edit_yaml(R"(\n  - \{name: iiwa_joint_7[^\n]*)", "");
  edit_yaml(R"(\nhome:[^\n]*)", "");                   // optional per-joint arrays: drop them so
  edit_yaml(R"(\ngains:[^\n]*\n[^\n]*\n[^\n]*)", "");  // the URDF comparison is what fails
  const std::string e = load_error();
  EXPECT_NE(e.find("joint count mismatch: 'joints' lists 6"), std::string::npos) << e;
  EXPECT_NE(e.find("has 7 movable joints"), std::string::npos) << e;
}

TEST_F(RobotConfigTest, WrongJointNameOrder) {
  edit_yaml("name: iiwa_joint_1,", "name: iiwa_joint_x,");
  EXPECT_NE(load_error().find("joints[0] is 'iiwa_joint_x', the URDF chain has 'iiwa_joint_1'"), std::string::npos);
}

TEST_F(RobotConfigTest, BadLimitsAndValues) {
  edit_yaml("torque: 320}", "torque: 0}");
  EXPECT_NE(load_error().find("torque limit = 0, expected a finite value > 0"), std::string::npos);
  yaml_ = slurp(robot_yaml("iiwa14"));
  edit_yaml(R"(gravity: \[0.0, 0.0, -9.81\])", "gravity: [0.0, -9.81]");
  EXPECT_NE(load_error().find("'gravity' has 2 values, expected 3"), std::string::npos);
  yaml_ = slurp(robot_yaml("iiwa14"));
  edit_yaml("height: 0.10 ", "height: lots ");
  EXPECT_NE(load_error().find("key 'height' has a value of the wrong type"), std::string::npos);
  yaml_ = slurp(robot_yaml("iiwa14"));
  edit_yaml("source: auto ", "source: filtered ");
  EXPECT_NE(load_error().find("velocity_estimate.source is 'filtered': expected auto, hal or observer"),
            std::string::npos);
  yaml_ = slurp(robot_yaml("iiwa14"));
  edit_yaml("observer_hz: 20 ", "observer_hz: 0 ");
  EXPECT_NE(load_error().find("velocity_estimate.observer_hz = 0, expected a finite value > 0"), std::string::npos);
  yaml_ = slurp(robot_yaml("iiwa14"));
  edit_yaml("plant: realistic", "plant: perfect");
  EXPECT_NE(load_error().find("sim.plant is 'perfect': expected realistic or ideal"), std::string::npos);
}

// A section or entry of the wrong kind — a scalar or a list where a mapping belongs, a key that
// is not a name — is refused with a RobotConfigError naming it, not yaml-cpp's BadSubscript or bad
// conversion escaping load_robot (found by tests/fuzz/fuzz_robot_yaml: `sim` given a scalar).
TEST_F(RobotConfigTest, SectionsOfTheWrongKindAreRefusedNamingThem) {
  const std::string base = yaml_;
  const std::string head = base.substr(0, base.find("\nsim:") + 1);  // sim: is the last section
  const std::pair<std::string, std::string> cases[] = {
      {head + "sim: 5\n", "sim: expected a mapping with 'plant'"},
      {head + "sim:\n  table: [1, 2]\n", "sim.table: expected a mapping"},
      {std::regex_replace(base, std::regex("\nvelocity_estimate:"), "\nvelocity_estimate: 5\nvelocity_was:"),
       "velocity_estimate: expected a mapping"},
      {std::regex_replace(base, std::regex("\ngains:"), "\ngains: [1, 2]\ngains_was:"), "gains: expected a mapping"},
      {std::regex_replace(base, std::regex("\njoints:\n"), "\njoints: [5, 6]\njoints_was:\n"),
       "joints[0]: expected a mapping"},
      {base + "locked_joints: {[a]: 1}\n", "locked_joints: a key that is not a joint name"},
      {base + "locked_joints: {iiwa_joint_3: abc}\n",
       "locked_joints: key 'iiwa_joint_3' has a value of the wrong type"},
  };
  for (const auto& [text, expected] : cases) {
    yaml_ = text;
    const std::string why = load_error();
    EXPECT_NE(why.find(expected), std::string::npos) << "expected '" << expected << "', got '" << why << "'";
  }
}

TEST_F(RobotConfigTest, FtLimitsAreCheckedAxisByAxis) {
  const std::string good = yaml_;
  EXPECT_EQ(load_error(), "");
  edit_yaml(R"(hal_force: \[80, 80, 80\])", "hal_force: [80, 30, 80]");
  std::string e = load_error();
  EXPECT_NE(e.find("ft_limits.hal_force[y] = 30 N is below force[y] = 40 N"), std::string::npos) << e;
  yaml_ = good;
  edit_yaml(R"(torque: \[5, 5, 5\])", "torque: [5, -1, 5]");
  e = load_error();
  EXPECT_NE(e.find("ft_limits.torque[1] = -1, expected a finite value > 0"), std::string::npos) << e;
  yaml_ = good;
  edit_yaml(R"(hal_torque: \[10, 10, 10\])", "hal_torque: [10, 10]");
  e = load_error();
  EXPECT_NE(e.find("'hal_torque' has 2 values, expected 3"), std::string::npos) << e;
  yaml_ = good;
  edit_yaml("sensor_frame: ft_sensor[^\n]*\n", "");
  edit_yaml("tool_frame: tool[^\n]*\n", "");
  e = load_error();
  EXPECT_NE(e.find("ft_limits given but the robot has no F/T sensor"), std::string::npos) << e;
}

}  // namespace
}  // namespace torquelab::testing
