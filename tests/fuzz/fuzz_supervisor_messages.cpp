// libFuzzer target: what torquelab-supervisor does with the bytes it receives — the decode of
// every channel it subscribes to (<P>_JOINT_STATE, <P>_FT on the control thread; <P>_SETPOINT,
// <P>_SUPERVISOR_REQUEST, <P>_HAL_STATUS on the service thread: controllers/supervisor/
// lcm_node.cpp) and its validation after decode (messages.h), then Supervisor::cycle() on every
// accepted state with the newest accepted F/T reading (hold in control, iiwa14 with its sensor).
//
// Input: records [kind][flags][u16 size][LCM bytes]; kind % 5: 0 joint_state_t, 1 wrench_t,
// 2 setpoint_t, 3 supervisor_request_t, 4 hal_status_t. For a joint state, flags bit 0 = the HAL
// applied the previous command (seed from torque_applied), bit 1 = reseed.
// Promise checked beyond the sanitizers: a cycle that returns kOk commands finite torques within
// ±joints[].torque.
#include <cmath>
#include <memory>
#include <string>

#include "controllers/supervisor/messages.h"
#include "controllers/supervisor/supervisor.h"
#include "fuzz_input.h"
#include "lcmtypes/channels.h"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace {
using namespace torquelab;
using fuzz::fail;
using fuzz::Input;
constexpr const char* kTarget = "fuzz_supervisor_messages";

const RobotDescription& robot() {
  static const RobotDescription r = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Input in(data, size);
  const RobotDescription& r = robot();
  supervisor::Supervisor sup(r);  // hold in control, first cycle ahead: every input starts alike
  joint_state_t state;
  wrench_t ft_msg;
  WrenchReading ft;
  bool have_ft = false;
  while (in.left() > 0) {
    const uint8_t kind = in.u8(), flags = in.u8();
    const auto bytes = in.take(in.u16());
    const void* p = bytes.data();
    const auto n = static_cast<int64_t>(bytes.size());
    switch (kind % 5) {
      case 0: {
        auto m = channels::decode<joint_state_t>(p, n);
        if (!m || !supervisor::state_fits(*m, sup.num_joints())) break;
        state = std::move(*m);
        const supervisor::JointStateView v = supervisor::state_view(state, flags & 1);
        if (sup.cycle(v, have_ft ? &ft : nullptr, flags & 2) != supervisor::CycleResult::kOk) break;
        const VectorN& tau = sup.torque();
        for (int i = 0; i < sup.num_joints(); ++i)
          if (!std::isfinite(tau[i]) || std::abs(tau[i]) > r.config.joints[i].torque)
            fail(kTarget, "joint " + std::to_string(i + 1) + " command " + std::to_string(tau[i]));
        break;
      }
      case 1:
        if (auto m = channels::decode<wrench_t>(p, n)) {
          ft_msg = std::move(*m);
          ft = supervisor::wrench_reading(ft_msg);
          have_ft = true;
        }
        break;
      case 2:
        if (auto m = channels::decode<setpoint_t>(p, n)) {
          Setpoint sp;
          std::string why;
          if (!supervisor::to_setpoint(*m, sp, why) && why.empty()) fail(kTarget, "set-point refused without a reason");
          if (sp.num_values < 0 || sp.num_values > Setpoint::kMaxValues) fail(kTarget, "set-point value count");
        }
        break;
      case 3: (void)channels::decode<supervisor_request_t>(p, n); break;
      case 4: (void)channels::decode<hal_status_t>(p, n); break;
    }
  }
  return 0;
}
