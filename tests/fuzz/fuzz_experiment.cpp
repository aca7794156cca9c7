// libFuzzer target: the experiment-file parser (tools/torquelab/experiment_file.h) on fuzzed
// YAML. A bad file must be refused with UsageError naming the step and the expectation; any
// other exception, a crash or a sanitizer report is a finding.
#include <string>

#include "fuzz_input.h"
#include "torquelab/experiment_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace torquelab::cli;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Experiment x = parse_experiment(text, "fuzz.yaml");
    if (x.steps.empty()) torquelab::fuzz::fail("fuzz_experiment", "accepted an experiment without steps");
    for (const Step& s : x.steps) (void)s.shown();
  } catch (const UsageError& e) {
    if (e.message.empty()) torquelab::fuzz::fail("fuzz_experiment", "refusal without a message");
  }
  return 0;
}
