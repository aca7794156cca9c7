// Robustness matrix (issue 21, item 4): every shipped plugin on every shipped robot it supports,
// with its shipped parameters, through the real HAL (lockstep) and supervisor, on the standard
// goal set of test_defaults.cpp, under two plants besides the ideal one test_defaults runs:
//   realistic    the robot's own robot.yaml as shipped (its sim section's sensor, drive and
//                friction effects, `plant: realistic`);
//   wrong model  realistic, and the plant differs from the model every controller uses: an
//                unmodelled 1 kg payload at the tip, link masses and inertias alternately +10 %
//                and -10 % (base to tip), friction twice what robot.yaml says.
// Each run must end with no fallback and no HAL trip, the plugin still in charge. The tracking
// error (joint_pd: rad; task plugins: mm at the tip) and the press's force are recorded, one
// MATRIX line each, and the realistic runs must also meet issue 21's smoothness targets. The
// table is in bench/README.md ("Robustness matrix"), with the command that produces it.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "controllers/defaults_rig.h"

namespace torquelab::testing {
namespace {
namespace fs = std::filesystem;

// The realistic plant is the shipped robot.yaml's (`sim: plant: realistic`): encoder counts and
// the drive's torque step from can.yaml, a one-step command delay, assumed ripple, friction and
// F/T noise, each value's source beside it there and in docs/simulation.md. The wrong model adds:
const std::vector<std::pair<std::string, std::string>> kWrongModel = {
    {"payload", "1.0"}, {"inertia_error", "0.1"}, {"friction_scale", "2.0"}};

enum class PlantKind { kRealistic, kWrongModel };

/// What a row shows. kHolds: no fallback, no HAL trip, every goal taken (and on the realistic
/// plant issue 21's smoothness targets). The others are claims that break, each for the reason
/// written in its row; the test checks that they still break that way, so a fix shows up as a
/// failure here that asks for the table to be updated.
enum class Expect {
  kHolds,
  kRough,     // stays in charge, but p99 |Δτ| above the 0.2 N·m target
  kPressOff,  // stays in charge, but the press's mean force outside 10 N ± 30 %
  kStops,     // a fallback, a HAL trip, or a goal refused
};

struct MatrixCase {
  Case c;
  PlantKind plant;
  Expect expect = Expect::kHolds;
  const char* why = "";  // for a claim that breaks
};

/// A copy of the shipped robots/ folder (URDFs are named relative to it) with `keys` set in the
/// sim: section of robot `name`'s robot.yaml (a key present is replaced, one absent added).
/// Returns the copy's robot.yaml.
std::string robot_with(const std::string& name, const std::vector<std::pair<std::string, std::string>>& keys,
                       const std::string& tag) {
  const fs::path root = fs::temp_directory_path() / ("torquelab_robust_" + std::to_string(::getpid()) + "_" + tag);
  fs::remove_all(root);
  fs::create_directories(root);
  fs::copy(fs::path(TORQUELAB_SOURCE_DIR) / "robots", root / "robots", fs::copy_options::recursive);
  const fs::path file = root / "robots" / name / "robot.yaml";
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  size_t sim = lines.size();
  for (size_t i = 0; i < lines.size(); ++i)
    if (lines[i].rfind("sim:", 0) == 0) sim = i;
  if (sim == lines.size()) {
    lines.push_back("sim:");
    sim = lines.size() - 1;
  }
  size_t end = sim + 1;  // the section: indented, blank or comment lines after "sim:"
  while (end < lines.size() && (lines[end].empty() || lines[end][0] == ' ' || lines[end][0] == '#')) ++end;
  for (const auto& [key, value] : keys) {
    bool found = false;
    for (size_t i = sim + 1; i < end; ++i)
      if (lines[i].rfind("  " + key + ":", 0) == 0) {
        lines[i] = "  " + key + ": " + value;
        found = true;
      }
    if (!found) {
      lines.insert(lines.begin() + static_cast<long>(sim) + 1, "  " + key + ": " + value);
      ++end;
    }
  }
  std::ofstream out(file);
  for (const auto& l : lines) out << l << "\n";
  return file.string();
}

class Robustness : public ::testing::TestWithParam<MatrixCase> {};

TEST_P(Robustness, NoFallbackNoTripOnARealisticPlantAndOnAWrongModel) {
  const MatrixCase m = GetParam();
  const Case& c = m.c;
  const std::string plugin = c.plugin;
  Case realistic = c;
  realistic.plant = "realistic";
  CaseResult r;
  if (m.plant == PlantKind::kWrongModel) {
    const std::string robot = robot_with(c.robot, kWrongModel, std::string(c.plugin) + "_wrong");
    run_case(realistic, robot, r);
    fs::remove_all(fs::path(robot).parent_path().parent_path().parent_path());
  } else {
    run_case(realistic, c.robot, r);
  }
  if (HasFatalFailure()) return;
  const char* plant = m.plant == PlantKind::kWrongModel ? "wrong-model" : c.can ? "real-CAN" : "realistic";
  const bool joint = plugin == "joint_pd";
  const bool in_charge = r.fallbacks == 0 && r.active == plugin && r.hal_state == int(hal_status_t::STATE_ENABLED) &&
                         r.goal_refused.empty();
  std::printf(
      "MATRIX %-12s %-22s %-11s fallbacks %lld  HAL %s  tracking %.4f %s  rate-limited %.2f %%  |dtau| p99 %.3f "
      "N·m, above 0.5 N·m %.2f %%, >100 Hz %.4f N·m",
      c.robot, c.plugin, plant, r.fallbacks, r.hal_state == int(hal_status_t::STATE_ENABLED) ? "enabled" : "tripped",
      r.tracking, joint ? "rad" : "mm", 100 * r.rate_limited, r.smooth.p99, 100 * r.smooth.above, r.smooth.hf_rms);
  if (r.press.contact_t >= 0)
    std::printf("  press: mean %.2f N (goal 10), %.2f..%.2f N, impact peak %.2f N", r.press_mean, r.press.band_min,
                r.press.band_max, r.press.peak);
  if (!r.goal_refused.empty()) std::printf("  goal refused: %s", r.goal_refused.c_str());
  if (!r.fallback_reason.empty()) std::printf("  fallback: %s", r.fallback_reason.c_str());
  if (m.expect != Expect::kHolds) std::printf("  BREAKS: %s", m.why);
  std::printf("\n");
  const bool press_ok = std::abs(r.press_mean - 10) <= 10 * kForceBand;
  switch (m.expect) {
    case Expect::kHolds:
      EXPECT_TRUE(in_charge) << "fallbacks " << r.fallbacks << " (" << r.fallback_reason << "), active " << r.active
                             << ", HAL state " << r.hal_state << " (" << r.hal_reason << "), goal refused '"
                             << r.goal_refused << "'";
      ASSERT_GT(r.smooth.cycles, 1000) << "commands under the plugin";
      if (plugin == "hybrid_force_position") {
        ASSERT_GE(r.press.contact_t, 0) << "no contact within 2 s of the press";
        EXPECT_TRUE(press_ok) << "press mean " << r.press_mean << " N";
      }
      if (m.plant == PlantKind::kRealistic) {
        EXPECT_LE(r.smooth.p99, kSmoothP99) << "p99 of the largest joint's |Δτ| per cycle, N·m";
        EXPECT_LE(r.smooth.above, kSmoothAboveShare) << "share of cycles changing a torque by more than 0.5 N·m";
        EXPECT_LT(r.rate_limited, kRateLimitedShareBound);
      }
      break;
    case Expect::kRough:
      EXPECT_TRUE(in_charge) << r.fallback_reason << r.goal_refused;
      EXPECT_GT(r.smooth.p99, kSmoothP99) << "no longer rough: update the matrix (" << m.why << ")";
      break;
    case Expect::kPressOff:
      EXPECT_TRUE(in_charge) << r.fallback_reason << r.goal_refused;
      EXPECT_FALSE(press_ok) << "the press now meets its goal: update the matrix (" << m.why << ")";
      break;
    case Expect::kStops:
      EXPECT_FALSE(in_charge) << "now stays in charge: update the matrix (" << m.why << ")";
      break;
  }
}

std::vector<MatrixCase> matrix() {
  const std::vector<std::pair<const char*, const char*>> supported = {
      {"iiwa14", "joint_pd"},          {"iiwa14", "computed_torque"},      {"iiwa14", "nullspace"},
      {"iiwa14", "hybrid_force_position"}, {"iiwa14_6dof", "joint_pd"},   {"iiwa14_6dof", "computed_torque"},
      {"iiwa14_6dof", "hybrid_force_position"}, {"planar2", "joint_pd"},   {"planar2", "computed_torque"},
      {"planar3", "joint_pd"},         {"planar3", "computed_torque"},     {"planar3", "nullspace"}};
  // The claims that break (measured 2026-12-21; bench/README.md "Robustness matrix").
  struct Break {
    const char *robot, *plugin;
    PlantKind plant;
    Expect expect;
    const char* why;
  };
  const char* light = "a 1 kg payload doubles this textbook arm's weight: hold sags it to the edge of its reach";
  const std::vector<Break> breaks = {
      {"planar2", "computed_torque", PlantKind::kWrongModel, Expect::kStops, light},
      {"planar3", "computed_torque", PlantKind::kWrongModel, Expect::kStops,
       "a 1 kg payload doubles this textbook arm's weight: the pose step overshoots to a HAL limit"},
      {"planar3", "nullspace", PlantKind::kWrongModel, Expect::kStops,
       "a 1 kg payload doubles this textbook arm's weight: the pose step trips the HAL's velocity limit"},
  };
  std::vector<MatrixCase> out;
  int port = 7601;  // 7601..7624, a range no other test uses
  for (PlantKind p : {PlantKind::kRealistic, PlantKind::kWrongModel})
    for (const auto& [robot, plugin] : supported) {
      MatrixCase m{Case{robot, plugin, port++, nullptr}, p};
      for (const Break& b : breaks)
        if (std::string(b.robot) == robot && std::string(b.plugin) == plugin && b.plant == p) {
          m.expect = b.expect;
          m.why = b.why;
        }
      out.push_back(m);
    }
  // The realistic plant over the CAN path too (the iiwa14, the robot with a can.yaml): the
  // emulated arm's plant adds the physical effects, its drives and bus the counts, the torque step
  // and the delay, lockstep. Ports 7640..7643.
  int can_port = 7640;
  for (const auto& [robot, plugin] : supported)
    if (std::string(robot) == "iiwa14") out.push_back(MatrixCase{Case{robot, plugin, can_port++, nullptr, true}, PlantKind::kRealistic});
  return out;
}

INSTANTIATE_TEST_SUITE_P(EveryPluginEveryRobot, Robustness, ::testing::ValuesIn(matrix()), [](const auto& info) {
  std::string s = std::string(info.param.c.robot) + "_" + info.param.c.plugin +
                  (info.param.plant == PlantKind::kWrongModel ? "_wrong_model" : "_realistic") +
                  (info.param.c.can ? "_can" : "");
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
});

}  // namespace
}  // namespace torquelab::testing
