// The per-cycle model set on iiwa14, side by side in one run, for torquelab's recursive engine,
// its Simbody engine and orocos KDL used as well as a user would (solvers built once, nothing
// allocated per call, the same Cholesky-based task algebra):
//   build/bench/model/bench_model --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
//
// FullSet      pose, J, J̇q̇, M, c, g, then M⁻¹, Λ, J̄, μ, p, Nᵀ and σ_min(J_task) (the SVD-class
//              singularity measure): what the supervisor computes every cycle (Model::compute).
// FullSetNoSvd the same without σ_min (Model::compute(…, false)).
// Engine       pose, J, J̇q̇, M, c, g only: the part where the engines differ.
// TaskAlgebra  M⁻¹, Λ, J̄, μ, p, Nᵀ from a filled ModelData, with and without σ_min: the part
//              all engines share (compute_task_space).
// Every benchmark reports allocs_per_call (operator new / malloc counted on this thread) and
// p50_us, the median of the per-call times (Time is the mean, clock reads included).
#include <benchmark/benchmark.h>

#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <console_bridge/console.h>
#include <algorithm>
#include <chrono>
#include <random>
#include <stdexcept>

#include "alloc/alloc_guard.h"
#include "model/model.h"

namespace {

using namespace torquelab;

const RobotDescription& robot() {
  static const RobotDescription r = load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  return r;
}

std::vector<std::pair<VectorN, VectorN>> states() {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::pair<VectorN, VectorN>> s(64);
  for (auto& [q, qd] : s) {
    q = VectorN::NullaryExpr(7, [&] { return u(rng); });
    qd = VectorN::NullaryExpr(7, [&] { return u(rng); });
  }
  return s;
}

// KDL as its documentation intends it: one chain, every solver and every result object built
// once; per call only the solvers' work. J̇q̇ from ChainJntToJacDotSolver (hybrid
// representation: base frame, tip origin, as torquelab's J̇q̇), M by ChainDynParam's composite
// inertias, c and g by its RNE. Results are copied into a ModelData (fixed capacity, ~120
// doubles) so that the task algebra is the same code as torquelab's.
class KdlFullSet {
 public:
  explicit KdlFullSet(const RobotDescription& robot) {
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);  // root-link inertia note
    KDL::Tree tree;
    const std::string urdf = robot.config.urdf_file.string();
    if (!kdl_parser::treeFromFile(urdf, tree)) throw std::runtime_error("kdl_parser failed on " + urdf);
    if (!tree.getChain(robot.config.base_frame, robot.config.tip_frame, chain_))
      throw std::runtime_error("no KDL chain " + robot.config.base_frame + " -> " + robot.config.tip_frame);
    const auto& g = robot.config.gravity;
    dyn_ = std::make_unique<KDL::ChainDynParam>(chain_, KDL::Vector(g[0], g[1], g[2]));
    jac_ = std::make_unique<KDL::ChainJntToJacSolver>(chain_);
    jacdot_ = std::make_unique<KDL::ChainJntToJacDotSolver>(chain_);
    jacdot_->setHybridRepresentation();
    fk_ = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain_);
    const unsigned n = chain_.getNrOfJoints();
    qv_ = KDL::JntArrayVel(n);
    c_.resize(n);
    g_.resize(n);
    M_.resize(n);
    J_.resize(n);
    axes_ = robot.config.task_axes;
  }

  /// pose, J, J̇q̇, M, c, g into d.
  void engine(const VectorN& q, const VectorN& qd, ModelData& d) {
    d.q = q;
    d.qd = qd;
    qv_.q.data = q;
    qv_.qdot.data = qd;
    fk_->JntToCart(qv_.q, X_);
    d.tip_position = Eigen::Map<const Eigen::Vector3d>(X_.p.data);
    d.tip_rotation = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(X_.M.data);
    d.tip_quaternion = Eigen::Quaterniond(d.tip_rotation);
    if (d.tip_quaternion.w() < 0) d.tip_quaternion.coeffs() *= -1;
    jac_->JntToJac(qv_.q, J_);
    d.J = J_.data;
    jacdot_->JntToJacDot(qv_, jdqd_);
    for (int i = 0; i < 6; ++i) d.Jdot_qd[i] = jdqd_[i];
    d.tip_twist.noalias() = d.J * d.qd;
    dyn_->JntToMass(qv_.q, M_);
    d.M = M_.data;
    dyn_->JntToCoriolis(qv_.q, qv_.qdot, c_);
    d.c = c_.data;
    dyn_->JntToGravity(qv_.q, g_);
    d.g = g_.data;
  }
  void compute(const VectorN& q, const VectorN& qd, ModelData& d, bool singularity_measure) {
    engine(q, qd, d);
    compute_task_space(axes_, singularity_measure, d);
  }

 private:
  KDL::Chain chain_;
  std::unique_ptr<KDL::ChainDynParam> dyn_;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac_;
  std::unique_ptr<KDL::ChainJntToJacDotSolver> jacdot_;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk_;
  KDL::JntArrayVel qv_;
  KDL::JntArray c_, g_;
  KDL::JntSpaceInertiaMatrix M_;
  KDL::Jacobian J_;
  KDL::Frame X_;
  KDL::Twist jdqd_;
  std::vector<int> axes_;
};

// Runs f(q, qd) over 64 rotating random states; counts the allocations of the timed calls and
// times each call (steady_clock, the last 65,536 calls) for the per-call median p50_us.
template <typename F>
void run(benchmark::State& st, F&& f) {
  const auto s = states();
  for (const auto& [q, qd] : s) f(q, qd);  // warm-up: first-call sizing is not the steady state
  std::vector<double> us(1 << 16);
  size_t k = 0, allocs = 0, calls = 0;
  for (auto _ : st) {
    const auto& [q, qd] = s[k++ % s.size()];
    const alloc::AllocationGuard guard;
    const auto t0 = std::chrono::steady_clock::now();
    f(q, qd);
    const auto t1 = std::chrono::steady_clock::now();
    allocs += guard.count();
    us[calls++ % us.size()] = std::chrono::duration<double, std::micro>(t1 - t0).count();
  }
  us.resize(std::min(calls, us.size()));
  if (!us.empty()) {
    std::nth_element(us.begin(), us.begin() + us.size() / 2, us.end());
    st.counters["p50_us"] = us[us.size() / 2];
  }
  st.counters["allocs_per_call"] = calls ? static_cast<double>(allocs) / static_cast<double>(calls) : 0.0;
}

void BM_FullSet_Recursive(benchmark::State& st) {
  Model m(robot(), "", EngineKind::Recursive);
  ModelData d = m.make_data();
  run(st, [&](const VectorN& q, const VectorN& qd) {
    m.compute(q, qd, d);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  });
}
void BM_FullSet_KDL(benchmark::State& st) {
  KdlFullSet kdl(robot());
  ModelData d = Model(robot()).make_data();
  run(st, [&](const VectorN& q, const VectorN& qd) {
    kdl.compute(q, qd, d, true);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  });
}
void BM_FullSet_Simbody(benchmark::State& st) {
  Model m(robot(), "", EngineKind::Simbody);
  ModelData d = m.make_data();
  run(st, [&](const VectorN& q, const VectorN& qd) {
    m.compute(q, qd, d);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  });
}
void BM_FullSetNoSvd_Recursive(benchmark::State& st) {
  Model m(robot(), "", EngineKind::Recursive);
  ModelData d = m.make_data();
  run(st, [&](const VectorN& q, const VectorN& qd) {
    m.compute(q, qd, d, false);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  });
}
void BM_FullSetNoSvd_KDL(benchmark::State& st) {
  KdlFullSet kdl(robot());
  ModelData d = Model(robot()).make_data();
  run(st, [&](const VectorN& q, const VectorN& qd) {
    kdl.compute(q, qd, d, false);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  });
}
void BM_Engine_Recursive(benchmark::State& st) {
  auto e = make_recursive_engine(robot(), robot().config.tip_frame);
  RawKinematics kin{};
  RawDynamics dyn{};
  run(st, [&](const VectorN& q, const VectorN& qd) {
    e->compute(q.data(), qd.data(), kin, &dyn);
    benchmark::DoNotOptimize(dyn.M);
  });
}
void BM_Engine_KDL(benchmark::State& st) {
  KdlFullSet kdl(robot());
  ModelData d = Model(robot()).make_data();
  run(st, [&](const VectorN& q, const VectorN& qd) {
    kdl.engine(q, qd, d);
    benchmark::DoNotOptimize(d.M.data());
  });
}
void task_algebra(benchmark::State& st, bool singularity_measure) {
  Model m(robot());
  const auto s = states();
  std::vector<ModelData> filled;
  for (const auto& [q, qd] : s) {
    filled.push_back(m.make_data());
    m.compute(q, qd, filled.back());
  }
  const std::vector<int>& axes = robot().config.task_axes;
  size_t k = 0;
  run(st, [&](const VectorN&, const VectorN&) {
    ModelData& d = filled[k++ % filled.size()];
    compute_task_space(axes, singularity_measure, d);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  });
}
void BM_TaskAlgebra(benchmark::State& st) { task_algebra(st, false); }
void BM_TaskAlgebraWithSvd(benchmark::State& st) { task_algebra(st, true); }

BENCHMARK(BM_FullSet_Recursive)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullSet_KDL)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullSet_Simbody)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullSetNoSvd_Recursive)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullSetNoSvd_KDL)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Engine_Recursive)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Engine_KDL)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TaskAlgebra)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TaskAlgebraWithSvd)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
