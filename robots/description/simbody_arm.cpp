#include "robots/description/simbody_arm.h"

namespace torquelab::simbody {
namespace {

SimTK::Transform to_transform(const Pose& p) {
  const SimTK::Quaternion q(p.quat_wxyz[0], p.quat_wxyz[1], p.quat_wxyz[2], p.quat_wxyz[3]);
  return SimTK::Transform(SimTK::Rotation(q), SimTK::Vec3(p.xyz[0], p.xyz[1], p.xyz[2]));
}

SimTK::Body::Rigid rigid_body(const LinkSpec& l) {
  const SimTK::Vec3 com(l.com[0], l.com[1], l.com[2]);
  const auto& i = l.inertia;
  // URDF inertia is about the COM; Simbody wants it about the body origin.
  const SimTK::Inertia about_origin =
      SimTK::Inertia(i[0], i[1], i[2], i[3], i[4], i[5]).shiftFromMassCenter(-com, l.mass);
  return SimTK::Body::Rigid(SimTK::MassProperties(l.mass, com, about_origin));
}

}  // namespace

const FrameOnBody& Arm::frame(const std::string& link) const {
  auto it = frames.find(link);
  if (it == frames.end()) throw RobotConfigError("no frame named '" + link + "' in the model");
  return it->second;
}

SimTK::Transform Arm::frame_transform(const SimTK::State& s, const std::string& link) const {
  const FrameOnBody& f = frame(link);
  return matter.getMobilizedBody(f.body).getBodyTransform(s) * f.X_BF;
}

void build_arm(const RobotDescription& robot, Arm& arm) {
  const auto& g = robot.config.gravity;
  arm.gravity = SimTK::Force::Gravity(arm.forces, arm.matter, SimTK::Vec3(g[0], g[1], g[2]));
  arm.frames[robot.root_link] = {SimTK::GroundIndex, SimTK::Transform()};
  std::map<std::string, SimTK::MobilizedBody::Pin> pins;
  for (const JointSpec& j : robot.joints) {
    const FrameOnBody parent = arm.frames.at(j.parent);
    const LinkSpec& child = *robot.find_link(j.child);
    const SimTK::Transform X_PJ = parent.X_BF * to_transform(j.origin);
    SimTK::MobilizedBody& parent_body = arm.matter.updMobilizedBody(parent.body);
    if (j.type == JointSpec::Type::Revolute && !j.locked) {
      if (!(child.mass > 0))
        throw RobotConfigError("joint '" + j.name + "' moves link '" + child.name + "', which has no mass");
      // The Pin turns about the common Z of F and M: rotate Z onto the URDF axis.
      const SimTK::Rotation R_JA(SimTK::UnitVec3(j.axis[0], j.axis[1], j.axis[2]), SimTK::ZAxis);
      SimTK::MobilizedBody::Pin pin(parent_body, X_PJ * SimTK::Transform(R_JA), rigid_body(child),
                                    SimTK::Transform(R_JA));
      pins.emplace(j.name, pin);
      arm.frames[child.name] = {pin.getMobilizedBodyIndex(), SimTK::Transform()};
      continue;
    }
    SimTK::Transform X_PC = X_PJ;
    if (j.locked) {
      const SimTK::UnitVec3 axis(j.axis[0], j.axis[1], j.axis[2]);
      X_PC = X_PJ * SimTK::Transform(SimTK::Rotation(j.locked_value, axis));
    }
    if (child.has_inertial && child.mass > 0) {
      SimTK::MobilizedBody::Weld weld(parent_body, X_PC, rigid_body(child), SimTK::Transform());
      arm.welded.push_back(weld);
      arm.frames[child.name] = {weld.getMobilizedBodyIndex(), SimTK::Transform()};
    } else {
      arm.frames[child.name] = {parent.body, X_PC};  // massless: a frame on the parent body
    }
  }
  for (int idx : robot.actuated) arm.joints.push_back(pins.at(robot.joints[idx].name));
}

}  // namespace torquelab::simbody
