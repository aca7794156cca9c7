// Builds a Simbody multibody system from a RobotDescription. Simbody-only header:
// include it only from translation units compiled with -UNDEBUG (see torquelab_use_simbody)
// and never together with Eigen. Used by the model engine and by the simulator, each with
// a system of its own (Simbody systems are not thread-safe).
#pragma once

#include <Simbody.h>

#include <map>
#include <string>
#include <vector>

#include "robots/description/robot.h"

namespace torquelab::simbody {

/// A named frame fixed on a mobilized body: X_BF maps frame F into body B.
struct FrameOnBody {
  SimTK::MobilizedBodyIndex body;
  SimTK::Transform X_BF;
};

/// The arm in Simbody. Construction order matters (system before its subsystems).
struct Arm {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::Force::Gravity gravity;
  std::vector<SimTK::MobilizedBody::Pin> joints;  // actuated joints, base to tip (robot.yaml order)
  std::vector<SimTK::MobilizedBody> welded;       // bodies on fixed (or locked) joints, by link name below
  std::map<std::string, FrameOnBody> frames;      // every URDF link → its frame on a mobilized body

  const FrameOnBody& frame(const std::string& link) const;
  /// X_GF of a named frame (state realized to Position).
  SimTK::Transform frame_transform(const SimTK::State& s, const std::string& link) const;
};

/// Adds the robot's bodies and gravity to `arm` (links with mass become bodies: Pin on a
/// revolute joint, Weld on a fixed or locked one; massless links become frames on their
/// nearest massive ancestor). Does not realize the topology: the caller may add forces first.
void build_arm(const RobotDescription& robot, Arm& arm);

}  // namespace torquelab::simbody
