// The supervisor's inbound messages after decoding (docs/channels.md): which decoded messages it
// accepts and what they become for the core. No LCM instance and no thread here: lcm_node.cpp
// receives and decodes (channels::decode_into), then asks these; the tests and the fuzz targets
// (tests/fuzz) call them directly.
#pragma once

#include <string>

#include "controllers/supervisor/supervisor.h"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::supervisor {

/// A joint state of this robot: num_joints == `num_joints` with that many positions and
/// velocities (the torque arrays may be missing). Anything else is dropped before it can
/// displace the newest good state. Allocation-free.
bool state_fits(const joint_state_t& m, int num_joints);

/// The view Supervisor::cycle() takes of `m` (which must outlive it). torque_measured only when
/// both torque arrays have num_joints entries; torque_applied then too if `seed_from_applied`
/// (the caller knows whether the HAL applied anything: lcm_node.cpp). Allocation-free.
JointStateView state_view(const joint_state_t& m, bool seed_from_applied);

/// The F/T reading of a wrench_t (sensor frame, status and seq copied).
WrenchReading wrench_reading(const wrench_t& m);

/// `m` as the core's Setpoint: false, with the reason in `why`, for an unknown kind. More than
/// Setpoint::kMaxValues values are Supervisor::set_goal's to refuse (out.num_values is the count
/// sent); the controller in charge judges the rest.
bool to_setpoint(const setpoint_t& m, Setpoint& out, std::string& why);

}  // namespace torquelab::supervisor
