// The full per-cycle model set (pose, J, J̇q̇, M, c, g, M⁻¹, Λ, J̄, μ, p, Nᵀ) on iiwa14 with
// three engines under the same torquelab::Model algebra, side by side in one run:
// torquelab's recursive engine (default), its Simbody engine, and orocos KDL.
//   build/bench/model/bench_model --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <random>

#include "model/model.h"
#include "support/kdl_reference.h"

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

void run(benchmark::State& st, Model& model) {
  ModelData d = model.make_data();
  const auto s = states();
  size_t k = 0;
  for (auto _ : st) {
    const auto& [q, qd] = s[k++ % s.size()];
    model.compute(q, qd, d);
    benchmark::DoNotOptimize(d.nullspace_projector.data());
  }
}

void BM_FullSet_Recursive(benchmark::State& st) {
  Model m(robot(), "", EngineKind::Recursive);
  run(st, m);
}
void BM_FullSet_Simbody(benchmark::State& st) {
  Model m(robot(), "", EngineKind::Simbody);
  run(st, m);
}
void BM_FullSet_KDL(benchmark::State& st) {
  Model m(robot(), "", testing::make_kdl_engine(robot(), robot().config.tip_frame));
  run(st, m);
}
BENCHMARK(BM_FullSet_Recursive)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullSet_Simbody)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullSet_KDL)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
