// `torquelab sweep`: names and values are checked before any run starts; a real sweep of the
// lockstep stack (two jobs at once, each on its own LCM port) gives one row per run, its figure
// moves with the parameter as the closed loop says it must, a value the controller refuses fails
// only its own run; and a line of `--plan` run by hand is the sweep's run (same figures).
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "lcmtypes/channels.h"
#include "torquelab/joint_state_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;

struct CliRun {
  int rc;
  std::string out;
};
CliRun run(const std::string& cmd) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  const int rc = ::pclose(p);
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text};
}
CliRun torquelab(const std::string& args) { return run(kBin + "/bin/torquelab " + args); }

fs::path scratch(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("torquelab_sweep_" + std::to_string(::getpid()) + "_" + tag);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// A CSV file as rows of name → field (fields in double quotes may hold commas).
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::vector<std::string>> lines;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields(1);
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = !quoted;
      } else if (c == ',' && !quoted) {
        fields.emplace_back();
      } else {
        fields.back() += c;
      }
    }
    lines.push_back(fields);
  }
  std::vector<std::map<std::string, std::string>> rows;
  for (size_t r = 1; r < lines.size(); ++r) {
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < lines[0].size() && c < lines[r].size(); ++c) row[lines[0][c]] = lines[r][c];
    rows.push_back(row);
  }
  return rows;
}

// A short lockstep experiment: joint PD to a start pose, then computed torque to a pose goal along
// a 0.5 s quintic, with 0.55 s of arm time until the end (about 1.2 s of arm time in all).
const std::string kShort =
    "name: short\nrobot: " + kSrc +
    "/robots/iiwa14/robot.yaml\nbackend: sim\nhal: {mode: lockstep}\nsteps:\n"
    "  - enable\n  - switch: {to: joint_pd, blend_ms: 50}\n"
    "  - goal: {joint: [0, 0.7853981633974483, 0, -1.5707963267948966, 0, 0.7853981633974483, 0], duration: 0.5}\n"
    "  - wait: 0.6\n  - switch: {to: computed_torque, blend_ms: 50}\n"
    "  - goal: {pose: [0.55, 0.1, 0.35], quat: [0, 0, 1, 0], duration: 0.5}\n  - wait: 0.55\n  - disable\n";

fs::path short_file(const fs::path& dir) {
  const fs::path f = dir / "short.yaml";
  std::ofstream(f) << kShort;
  return f;
}

TEST(Sweep, BadArgumentsAreRefusedBeforeAnyRunNamingWhatIsWrong) {
  const fs::path d = scratch("bad");
  const std::string file = short_file(d).string();
  struct Case {
    std::string args, expect;
  };
  const std::vector<Case> cases = {
      {"--param computed_torque.kpos=100,200", "computed_torque has no parameter 'kpos' (parameters: k_pos, d_pos"},
      {"--param computd_torque.k_pos=100", "no controller 'computd_torque' (controllers: computed_torque, hold"},
      {"--param computed_torque.k_pos=100,fast", "'fast' is not a finite number (in '100,fast')"},
      {"--param computed_torque.k_pos=100,", "trailing comma"},
      {"--param computed_torque.k_pos=100,,200", "'' is not a finite number"},
      {"--param computed_torque.k_pos", "(expected CONTROLLER.NAME=V1,V2,..., e.g."},
      {"--param k_pos=100", "(expected CONTROLLER.NAME=V1,V2,..., e.g."},
      {"--param computed_torque.k_pos=100 --jobs 0", "--jobs: '0' (expected a whole number 1..64)"},
      {"--param computed_torque.k_pos=100 --jobs 1.5", "--jobs: '1.5' (expected a whole number"},
      {"--param computed_torque.k_pos=100 --seeds 0", "--seeds: '0' (expected a whole number 1..10000)"},
      {"", "at least one --param CONTROLLER.NAME=V1,V2,..."},
      {"--param computed_torque.k_pos=1 --param computed_torque.k_pos=2", "given twice"},
      {"--param computed_torque.k_pos=1 --port-base 7900", "--port-base: only with --processes"},
  };
  for (const Case& c : cases) {
    const fs::path out = d / "out";
    const CliRun r = torquelab("sweep " + file + " " + c.args + " --out " + out.string());
    EXPECT_EQ(r.rc, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in:\n" << r.out;
    EXPECT_FALSE(fs::exists(out / "run-1")) << c.args << ": nothing may start";
    EXPECT_EQ(r.out.find("[1/"), std::string::npos) << c.args << ": no run may finish\n" << r.out;
  }
  fs::remove_all(d);
}

const std::string kGoalError = "p4_computed_torque_goal_error_mm";  // the computed-torque phase's

// One study (the sweep runs once; ctest runs each TEST in a process of its own): k_pos 30 and 600
// (1/s^2) and 3000, which is outside computed_torque's bounds [0, 2500]. Two at a time, each in one
// process (the default). Then its --plan on the stack's processes (--processes, ports 7824.., a range
// no other test uses), and one line of it run by hand: the same run on the other path.
TEST(Sweep, ASmallStudyItsFailedRunAndAPlanLineRunByHand) {
  const fs::path d = scratch("study");
  const std::string file = short_file(d).string();
  const std::string common = "sweep " + file + " --param computed_torque.k_pos=30,600,3000 --out ";
  const CliRun result = torquelab(common + (d / "out").string() + " --jobs 2");
  const auto rows = read_csv(d / "out" / "sweep.csv");
  {
    SCOPED_TRACE("one row per run; the error falls with the stiffness");
    EXPECT_EQ(result.rc, 1) << "one run failed, so the sweep exits 1\n" << result.out;
    ASSERT_EQ(rows.size(), 3u) << result.out;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(rows[k].at("run"), std::to_string(k + 1));
    EXPECT_EQ(rows[0].at("computed_torque.k_pos"), "30");
    EXPECT_EQ(rows[1].at("computed_torque.k_pos"), "600");
    ASSERT_EQ(rows[0].at("result"), "done") << rows[0].at("reason") << "\n" << result.out;
    ASSERT_EQ(rows[1].at("result"), "done") << rows[1].at("reason") << "\n" << result.out;
    for (const char* line : {"run 1  computed_torque.k_pos=30", "run 2  computed_torque.k_pos=600"})
      EXPECT_NE(result.out.find(line), std::string::npos) << "its progress line: " << line << "\n" << result.out;
    // Computed torque makes the task error obey ë + D ė + K e = 0: a 20 times stiffer K leaves the
    // tip much nearer its goal when the quintic has just ended (the lag of a second-order loop
    // behind a moving reference shrinks with K).
    ASSERT_TRUE(rows[0].count(kGoalError) && rows[1].count(kGoalError)) << result.out;
    const double soft = std::stod(rows[0].at(kGoalError)), stiff = std::stod(rows[1].at(kGoalError));
    EXPECT_GT(soft, 0.0);
    EXPECT_LT(stiff, 0.5 * soft) << "goal error at K=600 " << stiff << " mm, at K=30 " << soft << " mm";
    // Both ran the same arm time (lockstep: the file's, not the host's).
    EXPECT_EQ(rows[0].at("arm_s"), rows[1].at("arm_s"));
    EXPECT_TRUE(fs::exists(d / "out" / "sweep_goal_error.png")) << result.out;
  }
  {
    SCOPED_TRACE("a value the controller refuses fails only its run, with the reason");
    EXPECT_EQ(rows[2].at("computed_torque.k_pos"), "3000");
    EXPECT_EQ(rows[2].at("result"), "failed");
    const std::string& why = rows[2].at("reason");
    EXPECT_NE(why.find("k_pos = 3000 refused: outside the bounds [0, 2500]"), std::string::npos) << why;
    EXPECT_NE(result.out.find("computed_torque.k_pos=3000 is outside its bounds"), std::string::npos)
        << "the sweep says so before it starts\n"
        << result.out;
    EXPECT_EQ(rows[2].count(kGoalError) ? rows[2].at(kGoalError) : "", "") << "no figures of a run that did not run";
  }
  EXPECT_NE(result.out.find("each in one process (--in-process)"), std::string::npos) << result.out;
  SCOPED_TRACE("--plan --processes: one `torquelab experiment` per run on the stack's processes; line 2 run by hand "
               "is the sweep's run 2, which ran in one process");
  const std::string sweep = common + (d / "plan").string() + " --processes --port-base 7824";
  const CliRun plan = torquelab(sweep + " --plan");
  ASSERT_EQ(plan.rc, 0) << plan.out;
  EXPECT_FALSE(fs::exists(d / "plan" / "run-1")) << "--plan runs nothing";
  std::ifstream in(d / "plan" / "plan.txt");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 3u);
  for (size_t k = 0; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k].rfind(kBin + "/bin/torquelab experiment ", 0), 0u) << lines[k];
    EXPECT_NE(lines[k].find("--mode lockstep"), std::string::npos) << lines[k];
    EXPECT_NE(lines[k].find("--lcm-url 'udpm://239.255.76.67:" + std::to_string(7824 + k) + "?ttl=0'"),
              std::string::npos)
        << lines[k];
    EXPECT_EQ(lines[k].find("--in-process"), std::string::npos) << lines[k];
  }
  EXPECT_NE(lines[1].find("--param computed_torque.k_pos=600"), std::string::npos) << lines[1];
  // As a Slurm array task would: sed -n 2p plan.txt | bash. Then the table of what ran.
  const CliRun by_hand = run("sed -n 2p " + (d / "plan" / "plan.txt").string() + " | bash");
  ASSERT_EQ(by_hand.rc, 0) << by_hand.out;
  const CliRun collect = torquelab(sweep + " --collect");
  EXPECT_EQ(collect.rc, 1) << "runs 1 and 3 were not run\n" << collect.out;
  const auto planned = read_csv(d / "plan" / "sweep.csv");
  ASSERT_EQ(planned.size(), 3u) << collect.out;
  EXPECT_EQ(planned[0].at("result"), "failed");
  EXPECT_NE(planned[0].at("reason").find("not run"), std::string::npos) << planned[0].at("reason");
  ASSERT_EQ(planned[1].at("result"), "done") << planned[1].at("reason");
  // Lockstep runs are a pure function of file, parameters and seed, in one process or on the
  // stack's processes: the two recordings hold the same joint states, bit for bit, at every state
  // both hold (the logger of a busy host may lose some: each summary counts them, states_lost), and
  // the end of the run is the same.
  const auto by_seq = [](const fs::path& run_dir) {
    std::map<int64_t, std::vector<double>> q;
    for (const auto& e : fs::directory_iterator(run_dir))
      if (e.path().extension() == ".lcmlog") {
        lcm::LogFile log(e.path().string(), "r");
        while (const lcm::LogEvent* ev = log.readNextEvent()) {
          joint_state_t m;
          if (ev->channel == channels::joint_state("ARM") && m.decode(ev->data, 0, ev->datalen) == ev->datalen)
            q[m.seq] = m.position;
        }
      }
    return q;
  };
  const auto a = by_seq(d / "out" / "run-2"), b = by_seq(d / "plan" / "run-2");
  ASSERT_GT(a.size(), 1000u);
  ASSERT_GT(b.size(), 1000u);
  size_t both = 0, differ = 0;
  for (const auto& [seq, q] : a)
    if (b.count(seq)) {
      ++both;
      differ += b.at(seq) != q;
    }
  EXPECT_GT(both, 0.9 * std::max(a.size(), b.size())) << "states in both recordings";
  EXPECT_EQ(differ, 0u) << "of " << both << " joint states held by both";
  EXPECT_EQ(planned[1].at("arm_s"), rows[1].at("arm_s"));
  EXPECT_EQ(planned[1].at(kGoalError), rows[1].at(kGoalError));
  // With both recordings whole, every figure of the table agrees too. The phases' edges come from
  // the supervisor's status, published on its wall clock, so an edge can fall one cycle apart in
  // two runs with the same joint states: a phase's figures then differ by that cycle's share
  // (seen: 0.2216 vs 0.2211 % above 0.5 N·m). Numbers agree to 2 % (or 1e-3), text exactly.
  if (rows[1].at("states_lost") == "0" && planned[1].at("states_lost") == "0") {
    int compared = 0;
    for (const auto& [column, value] : rows[1]) {
      if (column == "wall_s" || column == "reason") continue;
      ASSERT_TRUE(planned[1].count(column)) << column;
      const std::string& other = planned[1].at(column);
      char* end_a = nullptr;
      char* end_b = nullptr;
      const double x = std::strtod(value.c_str(), &end_a), y = std::strtod(other.c_str(), &end_b);
      if (!value.empty() && *end_a == '\0' && !other.empty() && *end_b == '\0') {
        EXPECT_NEAR(y, x, std::max(1e-3, 0.02 * std::max(std::abs(x), std::abs(y)))) << column;
      } else {
        EXPECT_EQ(other, value) << column;
      }
      compared += column.rfind("p", 0) == 0;
    }
    EXPECT_GT(compared, 10) << "the phases' figures were compared";
  }
  fs::remove_all(d);
}

TEST(Sweep, SeedsRepeatEachCombinationWithSeedsOneToN) {
  const fs::path d = scratch("seeds");
  const CliRun plan = torquelab("sweep " + short_file(d).string() +
                                " --param computed_torque.k_pos=100,200 --param joint_pd.stiffness_scale=1 --seeds 3 "
                                "--plan --out " +
                                (d / "out").string());
  ASSERT_EQ(plan.rc, 0) << plan.out;
  std::ifstream in(d / "out" / "plan.txt");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 6u) << "2 x 1 combinations x 3 seeds";
  for (size_t k = 0; k < lines.size(); ++k) {
    EXPECT_NE(lines[k].find("--seed " + std::to_string(k % 3 + 1)), std::string::npos) << lines[k];
    EXPECT_NE(lines[k].find("--param computed_torque.k_pos=" + std::string(k < 3 ? "100" : "200")), std::string::npos)
        << lines[k];
    EXPECT_NE(lines[k].find("--param joint_pd.stiffness_scale=1"), std::string::npos) << lines[k];
    EXPECT_NE(lines[k].find("--in-process"), std::string::npos) << lines[k];
    EXPECT_EQ(lines[k].find("--lcm-url"), std::string::npos) << "no port in one process: " << lines[k];
  }
  fs::remove_all(d);
}

// --seeds reaches the simulated sensor: on a copy of the iiwa14 with more F/T noise (sim: ft_noise
// 0.5 N, shipped 0.1), seeds 1 and 2 give different contact-force readings and nearly the same
// motion, and seed 1 run again is seed 1 exactly.
TEST(Sweep, SeedsChangeTheSensorNoiseAndRepeatIt) {
  const fs::path d = scratch("noise");
  fs::create_directories(d / "robot");
  for (const auto& e : fs::directory_iterator(kSrc + "/robots/iiwa14"))
    fs::copy(e.path(), d / "robot" / e.path().filename(), fs::copy_options::recursive);
  {
    std::ifstream in(d / "robot" / "robot.yaml");
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    const auto at = yaml.find("ft_noise: 0.1 ");
    ASSERT_NE(at, std::string::npos) << "the iiwa14's sim section names ft_noise";
    yaml.replace(at, 13, "ft_noise: 0.5");
    std::ofstream(d / "robot" / "robot.yaml") << yaml;
  }
  std::string exp = kShort;
  const std::string shipped = kSrc + "/robots/iiwa14/robot.yaml";
  exp.replace(exp.find(shipped), shipped.size(), (d / "robot" / "robot.yaml").string());
  std::ofstream(d / "noisy.yaml") << exp;
  const std::string sweep = "sweep " + (d / "noisy.yaml").string() + " --param computed_torque.k_pos=600";
  const CliRun two = torquelab(sweep + " --seeds 2 --jobs 2 --out " + (d / "two").string());
  ASSERT_EQ(two.rc, 0) << two.out;
  const CliRun again = torquelab(sweep + " --seeds 1 --out " + (d / "again").string());
  ASSERT_EQ(again.rc, 0) << again.out;
  const auto rows = read_csv(d / "two" / "sweep.csv"), rerun = read_csv(d / "again" / "sweep.csv");
  ASSERT_EQ(rows.size(), 2u);
  ASSERT_EQ(rerun.size(), 1u);
  EXPECT_EQ(rows[0].at("seed"), "1");
  EXPECT_EQ(rows[1].at("seed"), "2");
  const std::string fz = "p4_computed_torque_fz_mean_N";
  ASSERT_TRUE(rows[0].count(fz) && rows[1].count(fz) && rerun[0].count(fz)) << two.out;
  EXPECT_NE(rows[0].at(fz), rows[1].at(fz)) << "two seeds, two noise sequences";
  // Computed torque reads no force, but the supervisor's velocity observer takes the contact
  // wrench into its prediction: the noise moves the arm by a trace, no more.
  EXPECT_NEAR(std::stod(rows[0].at(kGoalError)), std::stod(rows[1].at(kGoalError)), 0.05)
      << "mm: the noise barely moves the arm";
  if (rows[0].at("states_lost") == "0" && rerun[0].at("states_lost") == "0") {
    EXPECT_EQ(rerun[0].at(fz), rows[0].at(fz)) << "seed 1 again: the same noise";
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace torquelab::test
