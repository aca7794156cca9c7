// libFuzzer target: load_robot (robots/description/robot.h) on a fuzzed robot.yaml beside the
// shipped URDFs, then the model built from what it accepted. A bad file must be refused with
// RobotConfigError (naming the file, item and expectation); any other exception, a crash or a
// sanitizer report is a finding.
#include <string>

#include "fuzz_file.h"
#include "fuzz_input.h"
#include "model/model.h"
#include "robots/description/robot.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static torquelab::fuzz::FuzzFile file("robot.yaml");
  const auto& path = file.write(data, size);
  torquelab::RobotDescription robot;
  try {
    robot = torquelab::load_robot(path);
  } catch (const torquelab::RobotConfigError& e) {
    if (std::string(e.what()).empty()) torquelab::fuzz::fail("fuzz_robot_yaml", "refusal without a message");
    return 0;
  }
  // What load_robot accepts, the model must take (every consumer builds one from it).
  torquelab::Model model(robot);
  torquelab::ModelData d = model.make_data();
  const int n = robot.config.num_joints();
  model.compute(torquelab::VectorN::Zero(n), torquelab::VectorN::Zero(n), d);
  return 0;
}
