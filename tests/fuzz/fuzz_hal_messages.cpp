// libFuzzer target: what the HAL does with the bytes it receives on <P>_JOINT_COMMAND and
// <P>_HAL_REQUEST — channels::decode (hal/hal_lcm.cpp), then the safety core's validation
// (SafetyCore::on_command / on_request, as HalLoop hands them over) — interleaved with control
// cycles on fuzzed joint samples. The core starts ENABLED under a lease (the robot is iiwa14).
//
// Input: a sequence of records, each [kind] then for a message [patch lease][u16 size][LCM bytes]:
//   kind % 4 == 0  a joint_command_t buffer   (patch & 1: the current lease replaces the decoded
//   kind % 4 == 1  a hal_request_t buffer      one, so commands get past the lease check)
//   kind % 4 == 2  one cycle: n samples (position, velocity, torque as raw doubles), time step
//   kind % 4 == 3  a contact check on a raw wrench
// Promise checked beyond the sanitizers: from finite joint samples, every torque the core outputs
// is finite and within ±joints[].torque, whatever the messages said.
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "hal/safety.h"
#include "lcmtypes/channels.h"
#include "robots/description/robot.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/joint_command_t.hpp"

namespace {
using namespace torquelab;
using fuzz::fail;
using fuzz::Input;
constexpr const char* kTarget = "fuzz_hal_messages";

struct ZeroGravity : hal::GravitySource {
  void gravity(std::span<const double>, std::span<double> g) override {
    for (double& x : g) x = 1.0;
  }
};

const RobotConfig& robot() {
  static const RobotConfig r = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml").config;
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Input in(data, size);
  ZeroGravity gravity;
  const RobotConfig& r = robot();
  const int n = r.num_joints();
  hal::SafetyCore core(hal::SafetyConfig::from_robot(r, 1e-3, 0.02, true, false), &gravity, 42);
  double now = 0;
  core.on_request({1, static_cast<int8_t>(hal::RequestKind::Acquire), "fuzz", 0}, now);
  core.on_request({2, static_cast<int8_t>(hal::RequestKind::Enable), "fuzz", core.lease()}, now);
  int64_t seq = 0;
  core.on_state_published(seq);
  std::vector<hal::JointSample> samples(n);
  std::vector<hal::DriveState> drives(n, hal::DriveState::Enabled);
  std::vector<double> tau(n);
  while (in.left() > 0) {
    const uint8_t kind = in.u8();
    switch (kind % 4) {
      case 0: {
        const bool patch = in.u8() & 1;
        const auto bytes = in.take(in.u16());
        auto m = channels::decode<joint_command_t>(bytes.data(), static_cast<int64_t>(bytes.size()));
        if (!m) break;
        if (patch) m->lease = core.lease();
        // As HalLoop::on_command hands a decoded command to the core.
        const hal::CommandView v{m->state_seq, m->lease, m->num_joints, std::span<const double>(m->torque)};
        (void)hal::to_string(core.on_command(v, now));
        break;
      }
      case 1: {
        const bool patch = in.u8() & 1;
        const auto bytes = in.take(in.u16());
        auto m = channels::decode<hal_request_t>(bytes.data(), static_cast<int64_t>(bytes.size()));
        if (!m) break;
        if (patch) m->lease = core.lease();
        const hal::RequestView v{m->request_id, m->kind, m->requester, m->lease};
        (void)core.on_request(v, now);
        break;
      }
      case 2: {
        bool finite = true;
        for (auto& s : samples) {
          s = {in.f64(), in.f64(), in.f64()};
          finite = finite && std::isfinite(s.position) && std::isfinite(s.velocity) && std::isfinite(s.torque);
        }
        now += (in.u8() + 1) * 1e-4;
        core.on_state_published(++seq);
        const hal::DriveMode mode = core.cycle(samples, drives, now, tau);
        // The backend's samples are finite (drivers convert integers); from those, the output is.
        if (mode != hal::DriveMode::Torque || !finite) break;
        for (int i = 0; i < n; ++i)
          if (!std::isfinite(tau[i]) || std::abs(tau[i]) > r.joints[i].torque)
            fail(kTarget, "joint " + std::to_string(i + 1) + " torque " + std::to_string(tau[i]) + " (limit " +
                              std::to_string(r.joints[i].torque) + ") in state " + hal::to_string(core.state()));
        break;
      }
      case 3: {
        double w[6];
        for (double& x : w) x = in.f64();
        core.check_contact(w, static_cast<hal::FtStatus>(in.u8() % 4));
        break;
      }
    }
  }
  return 0;
}
