// Lock-step speed of the simulated plant: steps per wall-clock second of the 7-joint iiwa14
// (RK3 and RK-Merson at 1 ms fixed steps), with the tip pressing 20 N onto the table
// (contact active), in free air, and the full SimBackend cycle (read incl. F/T + write).
// Rates are wall-clock (UseRealTime). Target (issue 3): >= 10,000 steps/s with contact = 10x real time at 1 ms.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "model/model.h"
#include "sim/plant.h"
#include "sim/sim_backend.h"

namespace {

using torquelab::sim::Integrator;

torquelab::RobotDescription iiwa() {
  return torquelab::load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
}

/// The table raised to the sphere's lowest point at home; 1 s of τ = g + J_vᵀ F (F = 20 N
/// down) settles the press. Returns that torque, held constant while timing.
std::vector<double> press(torquelab::RobotDescription& r, torquelab::sim::PlantOptions o,
                          std::unique_ptr<torquelab::sim::Plant>& plant) {
  {
    torquelab::sim::PlantOptions free = o;
    free.table = false;
    torquelab::sim::Plant probe(r, free);
    r.config.sim.table.height = probe.tip_position()[2] - r.config.sim.tip_radius;
  }
  plant = std::make_unique<torquelab::sim::Plant>(r, o);
  torquelab::Model model(r);
  torquelab::ModelData d = model.make_data();
  torquelab::VectorN q(7), qd(7), tau(7);
  const Eigen::Vector3d F(0, 0, -20);
  for (int k = 0; k < 1000; ++k) {
    plant->true_joint_state(q.data(), qd.data());
    model.compute(q, qd, d);
    tau = d.g + d.J.topRows<3>().transpose() * F;
    plant->set_torque(tau.data());
    plant->step();
  }
  return std::vector<double>(tau.data(), tau.data() + 7);
}

void BM_PlantStep(benchmark::State& state) {
  torquelab::RobotDescription r = iiwa();
  torquelab::sim::PlantOptions o;
  o.integrator = state.range(0) == 0 ? Integrator::RungeKutta3 : Integrator::RungeKuttaMerson;
  const bool contact = state.range(1) != 0;
  std::unique_ptr<torquelab::sim::Plant> plant;
  std::vector<double> tau;
  if (contact) {
    tau = press(r, o, plant);
  } else {
    o.table = false;
    plant = std::make_unique<torquelab::sim::Plant>(r, o);
    torquelab::Model model(r);
    torquelab::ModelData d = model.make_data();
    torquelab::VectorN q(7), qd(7);
    plant->true_joint_state(q.data(), qd.data());
    model.compute(q, qd, d);
    tau.assign(d.g.data(), d.g.data() + 7);
  }
  plant->set_torque(tau.data());
  for (auto _ : state) plant->step();
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["in_contact"] = plant->in_contact() ? 1 : 0;
  state.counters["contact_N"] = plant->contact_force()[2];
  state.SetLabel(std::string(state.range(0) == 0 ? "RK3" : "RKMerson") + (contact ? ", contact" : ", free"));
}
BENCHMARK(BM_PlantStep)->ArgsProduct({{0, 1}, {1, 0}})->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

/// One HAL cycle through the backend: read() (joint state + F/T = realize to Acceleration)
/// and write() (stage τ, one step), pressing on the table.
void BM_SimBackendCycle(benchmark::State& state) {
  torquelab::RobotDescription r = iiwa();
  std::unique_ptr<torquelab::sim::Plant> probe;
  const std::vector<double> tau = press(r, {}, probe);
  torquelab::sim::SimBackendOptions bo;
  torquelab::sim::SimBackend backend(r, bo);
  double q[7], qd[7];
  probe->true_joint_state(q, qd);
  backend.plant().reset(q, qd);
  auto drives = backend.drives();
  for (auto* d : drives) d->enable();
  for (int k = 0; k < 200; ++k) {  // ramp through the firmware rate limit, settle
    backend.read();
    for (int i = 0; i < 7; ++i) drives[i]->write_torque(tau[i]);
    backend.write();
  }
  double fz = 0;
  for (auto _ : state) {
    backend.read();
    fz = backend.ft_sensor()->read().force[2];
    for (int i = 0; i < 7; ++i) drives[i]->write_torque(tau[i]);
    backend.write();
  }
  benchmark::DoNotOptimize(fz);
  state.counters["cycles_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["in_contact"] = backend.plant().in_contact() ? 1 : 0;
  state.counters["contact_N"] = backend.plant().contact_force()[2];
}
BENCHMARK(BM_SimBackendCycle)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
