// libFuzzer target: load_can_config and to_master_config (hal/can/master/can_config.h) on a
// fuzzed can.yaml. A bad file must be refused with CanConfigError (load) or
// std::invalid_argument (to_master_config), naming the key and the value; any other exception,
// a crash or a sanitizer report is a finding.
#include <stdexcept>
#include <string>

#include "fuzz_file.h"
#include "fuzz_input.h"
#include "hal/can/master/can_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace torquelab::can::master;
  static torquelab::fuzz::FuzzFile file("can.yaml");
  const auto& path = file.write(data, size);
  CanBackendConfig c;
  try {
    c = load_can_config(path);
  } catch (const CanConfigError& e) {
    if (std::string(e.what()).empty()) torquelab::fuzz::fail("fuzz_can_yaml", "refusal without a message");
    return 0;
  }
  try {
    const CanMasterConfig m = to_master_config(c);
    if (m.cycle_ns <= 0)
      torquelab::fuzz::fail("fuzz_can_yaml", "accepted with a cycle of " + std::to_string(m.cycle_ns) + " ns");
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
