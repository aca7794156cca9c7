// `torquelab model` as a user runs it: its JSON agrees with an independent library (KDL)
// to 1e-8 relative on M, g, c, J; bad input exits 2 with a message.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "model/model_fixtures.h"
#include "support/kdl_reference.h"

namespace torquelab::testing {
namespace {

struct CliRun {
  int status;
  std::string out;
};

CliRun run_cli(const std::string& args, const std::string& cwd = ".") {
  const std::string cmd =
      "cd '" + cwd + "' && " + std::string(TORQUELAB_BINARY_DIR) + "/bin/torquelab " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int st = pclose(p);
  return {WEXITSTATUS(st), out};
}

Eigen::MatrixXd matrix(const nlohmann::json& j) {
  Eigen::MatrixXd m(j.size(), j[0].size());
  for (size_t r = 0; r < j.size(); ++r)
    for (size_t c = 0; c < j[r].size(); ++c) m(r, c) = j[r][c].get<double>();
  return m;
}
Eigen::VectorXd vector(const nlohmann::json& j) {
  Eigen::VectorXd v(j.size());
  for (size_t i = 0; i < j.size(); ++i) v[i] = j[i].get<double>();
  return v;
}

TEST(ModelCli, JsonAgreesWithKdl) {
  const auto yaml = robot_yaml("iiwa14");
  const RobotDescription robot = load_robot(yaml);
  const auto& gv = robot.config.gravity;
  KdlReference kdl(robot.config.urdf_file.string(), "iiwa_link_0", "tool_tip", Eigen::Vector3d(gv[0], gv[1], gv[2]));
  KdlResult ref;
  std::mt19937 rng(99);
  VectorN q, qd;
  for (int k = 0; k < 3; ++k) {
    random_state(robot.config, rng, q, qd);
    auto csv = [](const VectorN& v) {
      std::string s;
      char b[64];
      for (int i = 0; i < v.size(); ++i) {
        std::snprintf(b, sizeof b, "%s%.17g", i ? "," : "", v[i]);
        s += b;
      }
      return s;
    };
    const CliRun r = run_cli("model --robot " + yaml.string() + " --q " + csv(q) + " --qd " + csv(qd) + " --json");
    ASSERT_EQ(r.status, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    for (const char* key :
         {"gravity", "tip_frame", "q", "qd", "pose", "J", "Jdot_qd", "M", "c", "g", "Lambda", "mu", "p", "Jbar", "N_T"})
      EXPECT_TRUE(j.contains(key)) << key;
    kdl.compute(q, qd, ref);
    EXPECT_LT(rel_err(matrix(j["M"]), ref.M), 1e-8);
    EXPECT_LT(rel_err(vector(j["g"]), ref.g), 1e-8);
    EXPECT_LT(rel_err(vector(j["c"]), ref.c), 1e-8);
    EXPECT_LT(rel_err(matrix(j["J"]), ref.J), 1e-8);
    EXPECT_LT(rel_err(vector(j["pose"]["position"]), ref.position), 1e-12);
    EXPECT_LT(rel_err(matrix(j["pose"]["rotation"]), ref.rotation), 1e-12);
    const Eigen::VectorXd qw = vector(j["pose"]["quaternion_wxyz"]);
    const Eigen::Matrix3d R = Eigen::Quaterniond(qw[0], qw[1], qw[2], qw[3]).toRotationMatrix();
    EXPECT_LT(rel_err(R, ref.rotation), 1e-9);
    EXPECT_EQ(j["tip_frame"], "tool_tip");
  }
}

TEST(ModelCli, ReadableOutputWithoutJson) {
  const CliRun r = run_cli("model --robot " + robot_yaml("planar2").string() + " --q 0.3,-0.7 --qd 0.5,1.2");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("M (kg m^2) (2x2)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0.607877"), std::string::npos) << r.out;  // M11 of the reference table
}

TEST(ModelCli, BadInputExitsTwoWithMessage) {
  const std::string robot = " --robot " + robot_yaml("iiwa14").string();
  CliRun r = run_cli("model" + robot + " --q 0,0,0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("got 3 values, expected 7"), std::string::npos) << r.out;
  r = run_cli("model" + robot + " --q 0,0,0,abc,0,0,0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("'abc' is not a finite number"), std::string::npos) << r.out;
  r = run_cli("model" + robot + " --q 0,0,0,nan,0,0,0");
  EXPECT_EQ(r.status, 2);
  r = run_cli("model" + robot + " --q 0,0,0,0,0,0,0 --qd 1,2");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("--qd: got 2 values, expected 7"), std::string::npos) << r.out;
  r = run_cli("model --robot /nonexistent/robot.yaml --q 0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("robot config not found"), std::string::npos) << r.out;
  r = run_cli("model" + robot + " --q 0,0,0,0,0,0,0 --tip nowhere");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("tip frame 'nowhere'"), std::string::npos) << r.out;
}

// A relative robot path outside the working directory is looked up in the installed
// share/torquelab (none for a build-tree program) and then in the source tree; found nowhere, the
// message lists where it looked (robots/description/install_paths.h).
TEST(ModelCli, ARelativeRobotPathIsFoundFromAnyFolderOrRefusedNamingWhereItLooked) {
  CliRun r = run_cli("model --robot robots/iiwa14/robot.yaml --q 0,0,0,0,0,0,0 --json", "/");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["robot"], "iiwa14");
  r = run_cli("model --robot robots/nope/robot.yaml --q 0", "/");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("robots/nope/robot.yaml: robot config not found (looked in: /, " +
                       std::string(TORQUELAB_SOURCE_DIR) + ")"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace torquelab::testing
