#include "model/model_engine.h"

#include "robots/description/simbody_arm.h"

namespace torquelab {

namespace {

class SimbodyEngine final : public ModelEngine {
 public:
  SimbodyEngine(const RobotDescription& robot, const std::string& tip_frame);
  int num_joints() const override { return n; }
  void compute(const double* q, const double* qd, RawKinematics& kin, RawDynamics* dyn) override;
  void frame_pose(const double* q, const std::string& frame, double position[3], double rotation[9]) override;

 private:
  simbody::Arm arm;
  SimTK::State state;
  SimTK::MobilizedBodyIndex tip_body;
  SimTK::Vec3 tip_in_body;
  SimTK::Rotation R_body_tip;
  int n = 0;
  // Preallocated so compute() does not allocate.
  SimTK::Matrix M, JF;
  SimTK::Vector c, f, no_mobility, no_udot;
  SimTK::Vector_<SimTK::SpatialVec> no_body_forces;
};

SimbodyEngine::SimbodyEngine(const RobotDescription& robot, const std::string& tip_frame) {
  SimbodyEngine& m = *this;
  simbody::build_arm(robot, m.arm);
  m.n = static_cast<int>(m.arm.joints.size());
  if (m.n > kMaxJoints)
    throw RobotConfigError(robot.config.config_file.string() + ": " + std::to_string(m.n) + " joints, at most " +
                           std::to_string(kMaxJoints) + " supported");
  m.arm.system.realizeTopology();
  m.state = m.arm.system.getDefaultState();
  const simbody::FrameOnBody& tip = m.arm.frame(tip_frame);
  m.tip_body = tip.body;
  m.tip_in_body = tip.X_BF.p();
  m.R_body_tip = tip.X_BF.R();
  m.M.resize(m.n, m.n);
  m.JF.resize(6, m.n);
  m.c.resize(m.n);
  m.f.resize(m.n);
  m.arm.system.realize(m.state, SimTK::Stage::Velocity);
  for (int i = 0; i < m.n; ++i)
    if (m.arm.joints[i].getFirstUIndex(m.state) != SimTK::UIndex(i))
      throw RobotConfigError("internal: joint " + std::to_string(i) + " is not mobility " + std::to_string(i));
}

void SimbodyEngine::compute(const double* q, const double* qd, RawKinematics& kin, RawDynamics* dyn) {
  SimbodyEngine& m = *this;
  SimTK::State& s = m.state;
  for (int i = 0; i < m.n; ++i) {
    m.arm.joints[i].setOneQ(s, 0, q[i]);
    m.arm.joints[i].setOneU(s, 0, qd[i]);
  }
  m.arm.system.realize(s, SimTK::Stage::Velocity);

  const SimTK::MobilizedBody& tip = m.arm.matter.getMobilizedBody(m.tip_body);
  const SimTK::Transform X_GB = tip.getBodyTransform(s);
  const SimTK::Vec3 p = X_GB * m.tip_in_body;
  const SimTK::Rotation R = X_GB.R() * m.R_body_tip;
  for (int r = 0; r < 3; ++r) {
    kin.position[r] = p[r];
    for (int col = 0; col < 3; ++col) kin.rotation[3 * r + col] = R[r][col];
  }
  // Simbody rows are [ω; v]; torquelab's are [v; ω].
  m.arm.matter.calcFrameJacobian(s, m.tip_body, m.tip_in_body, m.JF);
  for (int col = 0; col < m.n; ++col)
    for (int r = 0; r < 3; ++r) {
      kin.J[r * m.n + col] = m.JF(3 + r, col);
      kin.J[(3 + r) * m.n + col] = m.JF(r, col);
    }
  const SimTK::SpatialVec bias = m.arm.matter.calcBiasForFrameJacobian(s, m.tip_body, m.tip_in_body);
  for (int r = 0; r < 3; ++r) {
    kin.Jdot_qd[r] = bias[1][r];
    kin.Jdot_qd[3 + r] = bias[0][r];
  }
  if (!dyn) return;

  m.arm.matter.calcM(s, m.M);
  for (int r = 0; r < m.n; ++r)
    for (int col = 0; col < m.n; ++col) dyn->M[r * m.n + col] = m.M(r, col);
  // Residual with nothing applied and u̇ = 0 is c(q, u); gravity alone is −Jᵀ F_gravity.
  m.arm.matter.calcResidualForceIgnoringConstraints(s, m.no_mobility, m.no_body_forces, m.no_udot, m.c);
  m.arm.matter.multiplyBySystemJacobianTranspose(s, m.arm.gravity.getBodyForces(s), m.f);
  for (int i = 0; i < m.n; ++i) {
    dyn->c[i] = m.c[i];
    dyn->g[i] = -m.f[i];
  }
}

void SimbodyEngine::frame_pose(const double* q, const std::string& frame, double position[3], double rotation[9]) {
  SimbodyEngine& m = *this;
  for (int i = 0; i < m.n; ++i) m.arm.joints[i].setOneQ(m.state, 0, q[i]);
  m.arm.system.realize(m.state, SimTK::Stage::Position);
  const SimTK::Transform X = m.arm.frame_transform(m.state, frame);
  for (int r = 0; r < 3; ++r) {
    position[r] = X.p()[r];
    for (int col = 0; col < 3; ++col) rotation[3 * r + col] = X.R()[r][col];
  }
}

}  // namespace

std::unique_ptr<ModelEngine> make_simbody_engine(const RobotDescription& robot, const std::string& tip_frame) {
  return std::make_unique<SimbodyEngine>(robot, tip_frame);
}

}  // namespace torquelab
