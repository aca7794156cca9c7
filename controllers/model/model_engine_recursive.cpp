// The serial chain in world-frame, fixed-capacity Eigen storage (allocation-free per cycle):
// one velocity pass and recursive Newton–Euler for J̇q̇ and c, the composite-rigid-body
// algorithm for M and the subtree masses for g. Fixed and locked joints are merged into the
// moving body they hang on (composite inertia, parallel-axis theorem); massless links are
// frames on their body. Conventions as RawKinematics/RawDynamics: M q̈ + c + g = τ.
#include <Eigen/Geometry>
#include <map>

#include "model/model_engine.h"

namespace torquelab {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

Eigen::Isometry3d to_isometry(const Pose& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(p.quat_wxyz[0], p.quat_wxyz[1], p.quat_wxyz[2], p.quat_wxyz[3]).toRotationMatrix();
  X.translation() = Vec3(p.xyz[0], p.xyz[1], p.xyz[2]);
  return X;
}

struct FrameRef {
  int body = -1;                                        // -1 = the base (fixed)
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();  // frame in its body's frame
};

// One moving body per actuated joint; body frame = child link frame (joint frame turned by q).
struct Body {
  int parent = -1;
  Eigen::Isometry3d X_parent_joint = Eigen::Isometry3d::Identity();  // joint frame at q = 0 in parent body
  Vec3 axis = Vec3::UnitZ();                                         // in the joint (= body) frame
  double mass = 0;
  Vec3 mass_moment = Vec3::Zero();     // Σ m c, body frame (while merging)
  Mat3 inertia_origin = Mat3::Zero();  // about the body origin, body frame (while merging)
  Vec3 com = Vec3::Zero();             // body frame
  Mat3 inertia_com = Mat3::Zero();     // about the COM, body frame
};

Mat3 skew_sq(const Vec3& c) { return c.squaredNorm() * Mat3::Identity() - c * c.transpose(); }

class RecursiveEngine final : public ModelEngine {
 public:
  RecursiveEngine(const RobotDescription& robot, const std::string& tip_frame) {
    std::map<std::string, FrameRef> frames;
    frames[robot.root_link] = {};
    std::map<std::string, int> body_of_joint;
    for (const JointSpec& j : robot.joints) {
      const FrameRef parent = frames.at(j.parent);
      const Eigen::Isometry3d X_pj = parent.X * to_isometry(j.origin);
      const Vec3 axis(j.axis[0], j.axis[1], j.axis[2]);
      if (j.type == JointSpec::Type::Revolute && !j.locked) {
        Body b;
        b.parent = parent.body;
        b.X_parent_joint = X_pj;
        b.axis = axis;
        bodies_.push_back(b);
        frames[j.child] = {static_cast<int>(bodies_.size()) - 1, Eigen::Isometry3d::Identity()};
        body_of_joint[j.name] = static_cast<int>(bodies_.size()) - 1;
      } else {
        Eigen::Isometry3d X = X_pj;
        if (j.locked) X = X * Eigen::AngleAxisd(j.locked_value, axis);
        frames[j.child] = {parent.body, X};
      }
    }
    // Each link's inertia into its body, about the body origin.
    for (const LinkSpec& l : robot.links) {
      const FrameRef& f = frames.at(l.name);
      if (!l.has_inertial || f.body < 0 || !(l.mass > 0)) continue;
      Body& b = bodies_[f.body];
      const Vec3 c = f.X * Vec3(l.com[0], l.com[1], l.com[2]);
      Mat3 Ic;
      Ic << l.inertia[0], l.inertia[3], l.inertia[4], l.inertia[3], l.inertia[1], l.inertia[5], l.inertia[4],
          l.inertia[5], l.inertia[2];
      const Mat3 R = f.X.linear();
      b.mass += l.mass;
      b.mass_moment += l.mass * c;
      b.inertia_origin += R * Ic * R.transpose() + l.mass * skew_sq(c);
    }
    for (Body& b : bodies_) {
      b.com = b.mass > 0 ? Vec3(b.mass_moment / b.mass) : Vec3::Zero();
      b.inertia_com = b.inertia_origin - b.mass * skew_sq(b.com);
    }
    n_ = static_cast<int>(bodies_.size());
    if (n_ > kMaxJoints)
      throw RobotConfigError(robot.config.config_file.string() + ": " + std::to_string(n_) + " joints, at most " +
                             std::to_string(kMaxJoints) + " supported");
    for (int i = 0; i < n_; ++i)
      if (body_of_joint.at(robot.joints[robot.actuated[i]].name) != i || bodies_[i].parent != i - 1)
        throw RobotConfigError("internal: actuated joints are not a serial chain in order");
    auto it = frames.find(tip_frame);
    if (it == frames.end()) throw RobotConfigError("no frame named '" + tip_frame + "' in the model");
    tip_ = it->second;
    frames_ = std::move(frames);
    const auto& g = robot.config.gravity;
    gravity_ = Vec3(g[0], g[1], g[2]);
  }

  int num_joints() const override { return n_; }

  void compute(const double* q, const double* qd, RawKinematics& kin, RawDynamics* dyn) override {
    positions(q);
    // Tip pose.
    const Vec3 p_tip = tip_origin();
    const Mat3 R_tip = tip_.body < 0 ? tip_.X.linear() : Mat3(R_[tip_.body] * tip_.X.linear());
    for (int r = 0; r < 3; ++r) {
      kin.position[r] = p_tip[r];
      for (int c = 0; c < 3; ++c) kin.rotation[3 * r + c] = R_tip(r, c);
    }
    // J: column i = [z_i × (p_tip − o_i); z_i] for the joints below the tip body.
    for (int i = 0; i < n_; ++i) {
      const bool moves_tip = i <= tip_.body;
      const Vec3 v = moves_tip ? Vec3(z_[i].cross(p_tip - o_[i])) : Vec3::Zero();
      const Vec3 w = moves_tip ? z_[i] : Vec3::Zero();
      for (int r = 0; r < 3; ++r) {
        kin.J[r * n_ + i] = v[r];
        kin.J[(3 + r) * n_ + i] = w[r];
      }
    }
    // Velocity-only pass (q̈ = 0, no gravity): gives J̇ q̇ and, backwards, c(q, q̇); then M and g
    // from the composite inertias.
    forward(qd);
    if (tip_.body >= 0) {
      const int b = tip_.body;
      const Vec3 r = p_tip - o_[b];
      const Vec3 a_tip = a_[b] + wd_[b].cross(r) + w_[b].cross(w_[b].cross(r));
      for (int k = 0; k < 3; ++k) {
        kin.Jdot_qd[k] = a_tip[k];
        kin.Jdot_qd[3 + k] = wd_[b][k];
      }
    } else {
      for (double& x : kin.Jdot_qd) x = 0;
    }
    if (!dyn) return;
    backward(dyn->c);
    composite_dynamics(*dyn);
  }

  void frame_pose(const double* q, const std::string& frame, double position[3], double rotation[9]) override {
    positions(q);
    auto it = frames_.find(frame);
    if (it == frames_.end()) throw RobotConfigError("no frame named '" + frame + "' in the model");
    const FrameRef& f = it->second;
    const Vec3 p = f.body < 0 ? f.X.translation() : Vec3(o_[f.body] + R_[f.body] * f.X.translation());
    const Mat3 R = f.body < 0 ? f.X.linear() : Mat3(R_[f.body] * f.X.linear());
    for (int r = 0; r < 3; ++r) {
      position[r] = p[r];
      for (int c = 0; c < 3; ++c) rotation[3 * r + c] = R(r, c);
    }
  }

 private:
  Vec3 tip_origin() const {
    return tip_.body < 0 ? Vec3(tip_.X.translation()) : Vec3(o_[tip_.body] + R_[tip_.body] * tip_.X.translation());
  }

  // M by the composite-rigid-body algorithm and g from the subtree masses, both in world-frame
  // spatial algebra at the base origin (Featherstone, RBDA §6.2). Subtree i (bodies i..n−1):
  // mass m, first moment h = Σ m_k c_k, rotational inertia about the origin Ī = Σ I_k + m_k [c_k]ₓ[c_k]ₓᵀ.
  // Joint i's motion S_i = (z_i; o_i × z_i); the subtree's force for q̈_i = 1 at rest is
  // F_i = (Ī z_i + h × v_i; m v_i + z_i × h) with v_i = o_i × z_i, and M_ji = S_jᵀ F_i (j ≤ i).
  // g_i = z_i · ((h − m o_i) × (−gravity)): the torque that holds the subtree at rest.
  void composite_dynamics(RawDynamics& dyn) const {
    double m = 0;
    Vec3 h = Vec3::Zero();
    Mat3 I = Mat3::Zero();
    Vec3 v[kMaxJoints];
    for (int i = 0; i < n_; ++i) v[i] = o_[i].cross(z_[i]);
    for (int i = n_ - 1; i >= 0; --i) {
      const double mi = bodies_[i].mass;
      const Vec3 c = o_[i] + rc_[i];
      m += mi;
      h += mi * c;
      I += Iw_[i] + mi * skew_sq(c);
      const Vec3 n = I * z_[i] + h.cross(v[i]);
      const Vec3 f = m * v[i] + z_[i].cross(h);
      dyn.g[i] = z_[i].dot((h - m * o_[i]).cross(-gravity_));
      for (int j = 0; j <= i; ++j) {
        const double Mji = z_[j].dot(n) + v[j].dot(f);
        dyn.M[j * n_ + i] = Mji;
        dyn.M[i * n_ + j] = Mji;
      }
    }
  }

  // World pose of every body, joint axes, COMs and world inertias.
  void positions(const double* q) {
    for (int i = 0; i < n_; ++i) {
      const Body& b = bodies_[i];
      const Mat3 Rp = i == 0 ? Mat3::Identity() : R_[i - 1];
      const Vec3 op = i == 0 ? Vec3::Zero() : o_[i - 1];
      const Mat3 R_joint = Rp * b.X_parent_joint.linear();
      o_[i] = op + Rp * b.X_parent_joint.translation();
      z_[i] = R_joint * b.axis;
      R_[i] = R_joint * Eigen::AngleAxisd(q[i], b.axis).toRotationMatrix();
      rc_[i] = R_[i] * b.com;
      Iw_[i] = R_[i] * b.inertia_com * R_[i].transpose();
    }
  }

  // Forward recursion of velocities and of the accelerations at q̈ = 0 without gravity (the
  // velocity-product terms: J̇q̇ at the tip, c by backward()).
  void forward(const double* qd) {
    Vec3 w = Vec3::Zero(), wd = Vec3::Zero(), a = Vec3::Zero(), op = Vec3::Zero();
    for (int i = 0; i < n_; ++i) {
      const Vec3 r = o_[i] - op;
      a = a + wd.cross(r) + w.cross(w.cross(r));  // origin of body i, a point of the parent
      const double qdi = qd[i];
      wd = wd + w.cross(z_[i]) * qdi;
      w = w + z_[i] * qdi;
      w_[i] = w;
      wd_[i] = wd;
      a_[i] = a;
      op = o_[i];
    }
  }

  // Backward recursion: joint torques from the accelerations of the last forward().
  void backward(double* tau) {
    Vec3 f = Vec3::Zero(), nn = Vec3::Zero();
    for (int i = n_ - 1; i >= 0; --i) {
      const Body& b = bodies_[i];
      const Vec3 a_com = a_[i] + wd_[i].cross(rc_[i]) + w_[i].cross(w_[i].cross(rc_[i]));
      const Vec3 F = b.mass * a_com;
      const Vec3 N = Iw_[i] * wd_[i] + w_[i].cross(Iw_[i] * w_[i]);
      const Vec3 r_child = i + 1 < n_ ? Vec3(o_[i + 1] - o_[i]) : Vec3::Zero();
      nn = N + rc_[i].cross(F) + nn + r_child.cross(f);
      f = F + f;
      tau[i] = z_[i].dot(nn);
    }
  }

  std::vector<Body> bodies_;
  std::map<std::string, FrameRef> frames_;
  FrameRef tip_;
  Vec3 gravity_;
  int n_ = 0;
  // Per-cycle scratch, fixed capacity.
  Mat3 R_[kMaxJoints], Iw_[kMaxJoints];
  Vec3 o_[kMaxJoints], z_[kMaxJoints], rc_[kMaxJoints], w_[kMaxJoints], wd_[kMaxJoints], a_[kMaxJoints];
};

}  // namespace

std::unique_ptr<ModelEngine> make_recursive_engine(const RobotDescription& robot, const std::string& tip_frame) {
  return std::make_unique<RecursiveEngine>(robot, tip_frame);
}

}  // namespace torquelab
