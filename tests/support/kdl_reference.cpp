#include "support/kdl_reference.h"

#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <console_bridge/console.h>
#include <stdexcept>

namespace torquelab::testing {

struct KdlReference::Impl {
  KDL::Chain chain;
  std::unique_ptr<KDL::ChainDynParam> dyn;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac;
  std::unique_ptr<KDL::ChainJntToJacDotSolver> jacdot;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  KDL::JntArray q, qd, tmp;
  KDL::JntArrayVel qv;
  KDL::JntSpaceInertiaMatrix M;
  KDL::Jacobian J;
};

KdlReference::KdlReference(const std::string& urdf_file, const std::string& base, const std::string& tip,
                           const Eigen::Vector3d& gravity)
    : impl_(std::make_unique<Impl>()) {
  // kdl_parser warns that KDL ignores the root link's inertia: true and harmless (it is fixed).
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  KDL::Tree tree;
  if (!kdl_parser::treeFromFile(urdf_file, tree)) throw std::runtime_error("kdl_parser failed on " + urdf_file);
  if (!tree.getChain(base, tip, impl_->chain)) throw std::runtime_error("no KDL chain " + base + " -> " + tip);
  Impl& m = *impl_;
  const unsigned n = m.chain.getNrOfJoints();
  m.dyn = std::make_unique<KDL::ChainDynParam>(m.chain, KDL::Vector(gravity.x(), gravity.y(), gravity.z()));
  m.jac = std::make_unique<KDL::ChainJntToJacSolver>(m.chain);
  m.jacdot = std::make_unique<KDL::ChainJntToJacDotSolver>(m.chain);
  m.jacdot->setHybridRepresentation();
  m.fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(m.chain);
  m.q.resize(n);
  m.qd.resize(n);
  m.tmp.resize(n);
  m.qv = KDL::JntArrayVel(n);
  m.M.resize(n);
  m.J.resize(n);
}

KdlReference::~KdlReference() = default;

int KdlReference::num_joints() const { return static_cast<int>(impl_->chain.getNrOfJoints()); }

void KdlReference::compute(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, KdlResult& out) {
  Impl& m = *impl_;
  const int n = num_joints();
  m.q.data = q;
  m.qd.data = qd;
  m.qv.q = m.q;
  m.qv.qdot = m.qd;
  KDL::Frame X;
  m.fk->JntToCart(m.q, X);
  out.position = Eigen::Vector3d(X.p.x(), X.p.y(), X.p.z());
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.rotation(r, c) = X.M(r, c);
  m.jac->JntToJac(m.q, m.J);
  out.J = m.J.data;
  KDL::Twist jdqd;
  m.jacdot->JntToJacDot(m.qv, jdqd);
  for (int i = 0; i < 6; ++i) out.Jdot_qd[i] = jdqd[i];
  m.dyn->JntToMass(m.q, m.M);
  out.M = m.M.data;
  m.dyn->JntToCoriolis(m.q, m.qd, m.tmp);
  out.c = m.tmp.data;
  m.dyn->JntToGravity(m.q, m.tmp);
  out.g = m.tmp.data;
  (void)n;
}

}  // namespace torquelab::testing
