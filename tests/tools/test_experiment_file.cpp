// The experiment-file parser (tools/torquelab/experiment_file.h) on its own: what a bad file is
// refused with. (test_experiment.cpp runs the CLI on whole files and the stack.)
#include <gtest/gtest.h>

#include <string>

#include "torquelab/experiment_file.h"

namespace torquelab::cli {
namespace {

const std::string kHead = "name: t\nrobot: robots/planar2/robot.yaml\nbackend: sim\nsteps:\n";

std::string refusal(const std::string& yaml) {
  try {
    parse_experiment(yaml, "t.yaml");
  } catch (const UsageError& e) {
    return e.message;
  }
  ADD_FAILURE() << "accepted:\n" << yaml;
  return "";
}

// A key that is not a plain name — an anchor with no name after it, a null, a list — is a
// UsageError naming the step, not yaml-cpp's bad conversion escaping the parser (found by
// tests/fuzz/fuzz_experiment: `{&pose: [...]}` threw YAML::TypedBadConversion).
TEST(ExperimentFile, AKeyThatIsNotAPlainNameIsRefusedNamingTheStep) {
  for (const std::string step : {"  - goal: {&pose: [0.3, 0.8], duration: 1}\n", "  - {? [a, b] : 1}\n",
                                 "  - switch: {? [to] : joint_pd}\n", "  - ~: 1\n"}) {
    const std::string why = refusal(kHead + "  - enable\n" + step);
    EXPECT_NE(why.find("step 2"), std::string::npos) << step << " → " << why;
  }
  const std::string top = refusal("? [name] : t\nrobot: r\nbackend: sim\nsteps:\n  - enable\n");
  EXPECT_NE(top.find("t.yaml"), std::string::npos) << top;
}

TEST(ExperimentFile, AGoodFileGivesTheCommands) {
  const Experiment x =
      parse_experiment(kHead + "  - enable\n  - switch: {to: joint_pd, blend_ms: 100}\n  - wait: 1\n", "t.yaml");
  ASSERT_EQ(x.steps.size(), 3u);
  EXPECT_EQ(x.steps[1].shown(), "switch joint_pd --blend-ms 100");
  EXPECT_EQ(x.steps[2].seconds, 1.0);
}

}  // namespace
}  // namespace torquelab::cli
