// `torquelab check-plugin LIB.so [--robot ROBOT.yaml]`: is this library a controller the
// supervisor will load, and unload on a reload? Run by torquelab_add_controller after every build
// (the ABI check), and by hand. It checks, in order, stopping at the first failure:
//   1. the file is a 64-bit ELF shared object;
//   2. no STB_GNU_UNIQUE symbol (with one, dlclose keeps the old code mapped: a hot reload would
//      run it; -fno-gnu-unique, which torquelab_add_controller sets, prevents them);
//   3. the supervisor's loader accepts it: the factory and ABI symbols, the ABI version, the
//      declared parameters (validate_info), configure() on the robot;
//   4. start() and 1000 update()s at rest at the robot's home pose: τ finite, no allocation (the
//      allocation counter), the worst cycle time, the first output against g(q) (bumpless);
//   5. the damping the law puts on each joint at rest (−∂τ/∂q̇, finite differences) against the
//      discrete-time bound a = dt M⁻¹_jj b < 0.5 (a warning above it).
// Prints what it found (name, version, parameters, the cycle figures; --quiet: the first line, the
// warnings and ok);
// exit 0 ok, 1 failed, 2 usage.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "controllers/damping_probe.h"
#include "controllers/plugin_loader.h"
#include "alloc/alloc_guard.h"
#include "model/model.h"
#include "model/tool_load.h"
#include "torquelab/args.h"
#include "torquelab/elf_symbols.h"

namespace torquelab::cli {
namespace {
namespace fs = std::filesystem;

std::string needs_text(uint32_t needs) {
  std::string s;
  if (needs & kNeedFtSensor) s += "a wrist F/T sensor";
  if (needs & kNeedRedundant) s += std::string(s.empty() ? "" : ", ") + "a redundant arm (n > m)";
  if (s.empty()) s = "nothing of the robot";
  if (needs & kJointSpaceModelOnly) s += " (reads the joint-space model only)";
  return s;
}

int fail(const std::string& file, const std::string& what) {
  std::fprintf(stderr, "torquelab check-plugin: %s: FAILED: %s\n", file.c_str(), what.c_str());
  return 1;
}

/// A private folder for the loader's copies, removed on the way out.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "torquelab-check-XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("cannot create a temporary folder in " + t);
    path = t;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

int cmd_check_plugin(const Args& args) {
  const Options opt("check-plugin", args);
  const bool quiet = opt.flag("quiet");
  if (opt.positional().size() != 1) throw UsageError{"check-plugin: expected one library file (lib<name>.so)"};
  const std::string file = opt.positional()[0];
  if (!fs::exists(file)) return fail(file, "no such file");

  // 1-2: the file itself.
  std::vector<ElfSymbol> symbols;
  try {
    symbols = dynamic_symbols(fs::path(file));
  } catch (const ElfError& e) {
    return fail(file, e.what());
  }
  const std::vector<std::string> unique = gnu_unique_symbols(symbols);
  if (!unique.empty())
    return fail(file, std::to_string(unique.size()) + " STB_GNU_UNIQUE symbol(s), e.g. " + unique.front() +
                          ": dlclose cannot unmap this library, so `torquelab reload` would keep running the old "
                          "code. Compile with -fno-gnu-unique (torquelab_add_controller sets it; so must every "
                          "static library the plugin links)");

  // 3: the supervisor's loader, on the robot.
  const RobotDescription robot = load_robot(opt.get("robot").value_or("robots/iiwa14/robot.yaml"));
  Model model(robot);
  const int n = model.num_joints();
  VectorN q(n), qd = VectorN::Zero(n), tau_meas = VectorN::Zero(n);
  for (int i = 0; i < n; ++i) q[i] = i < static_cast<int>(robot.config.home.size()) ? robot.config.home[i] : 0.0;
  ControllerContext ctx{robot, model};
  ctx.num_joints = n;
  ctx.task_dim = model.task_dim();
  ctx.has_ft_sensor = robot.config.has_ft_sensor();
  if (ctx.has_ft_sensor) ctx.tip_to_sensor = ToolLoad::from_robot(robot).tip_to_sensor;
  TempDir tmp;
  PluginLoader loader(tmp.path);
  LoadedController lc;
  try {
    lc = loader.load(file, ctx);
  } catch (const std::exception& e) {
    return fail(file, e.what());
  }
  const ControllerInfo& info = lc.info;
  std::printf("%s: controller '%s' version %s, controller ABI %d, needs %s\n", file.c_str(), info.name.c_str(),
              info.version.c_str(), kControllerAbiVersion, needs_text(info.needs).c_str());
  if (!quiet)
    for (const ParamSpec& p : info.params)
      std::printf("  param %-22s %10g  [%g, %g] %s  %s\n", p.name.c_str(), p.default_value, p.min_value, p.max_value,
                  p.unit.c_str(), p.description.c_str());
  const std::string stem = fs::path(file).stem().string();
  if (stem != "lib" + info.name)
    std::printf("  note: the file is %s but the controller calls itself '%s' (`torquelab switch %s`)\n",
                fs::path(file).filename().c_str(), info.name.c_str(), info.name.c_str());

  // 4: the cycle at rest at home, with the parameters' defaults: start(), then kCycles updates
  // under the allocation counter, timed; the first output against the torque that holds the arm.
  ModelData d = model.make_data();
  model.compute(q, qd, d);
  std::vector<double> params;
  for (const ParamSpec& p : info.params) params.push_back(p.default_value);
  WrenchReading ft;
  if (ctx.has_ft_sensor) ft.status = WrenchReading::kOk;
  ControlInput in;
  in.model = &d;
  in.torque_measured = &tau_meas;
  in.ft = &ft;
  in.params = params;
  in.dt = 1e-3;  // s: the supervisor's nominal period (1 kHz)
  ControlOutput out;
  out.tau = VectorN::Zero(n);
  constexpr int kCycles = 1000;
  double worst_us = 0, first_step = 0;
  size_t allocations = 0;
  try {
    lc.controller->start(in);
    for (int k = 0; k < kCycles; ++k) {
      in.t = k * in.dt;
      const auto t0 = std::chrono::steady_clock::now();
      {
        alloc::AllocationGuard guard;
        lc.controller->update(in, out);
        allocations += guard.count();
      }
      worst_us =
          std::max(worst_us, std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      for (int i = 0; i < n; ++i)
        if (!std::isfinite(out.tau[i]))
          return fail(file, "update() at rest gave a non-finite torque at joint " + std::to_string(i + 1) +
                                " in cycle " + std::to_string(k + 1) + " (the supervisor would fall back to hold)");
      if (k == 0) first_step = (out.tau - d.g).cwiseAbs().maxCoeff();
    }
  } catch (const std::exception& e) {
    return fail(
        file, std::string("start()/update() at rest threw: ") + e.what() + " (the supervisor would fall back to hold)");
  }
  if (allocations > 0)
    return fail(file, "update() allocated " + std::to_string(allocations) + " times in " + std::to_string(kCycles) +
                          " cycles at rest: the control path must not allocate (size buffers in configure(); "
                          "TORQUELAB_ALLOC_TRACE=1 prints where)");

  // 5: the damping the law puts on each joint, -dtau/dqd at rest, against the discrete-time
  // bound (controllers/damping_probe.h).
  const JointDamping damping = measure_joint_damping(*lc.controller, model, q, in, d);
  const double worst_a = damping.worst_a;
  const int worst_joint = damping.joint;
  lc.controller->stop();
  if (!quiet)
    std::printf(
        "  %d cycles at rest at %s's home pose: 0 allocations, worst cycle %.1f us; first output vs the\n"
        "  torque holding the arm, max |tau - g(q)| = %.3g N·m (bumpless: ~0)\n"
        "  damping on the joints, a = dt M^-1 (-dtau/dqd): largest %.3g at joint %d (stable below 1 with a\n"
        "  cycle of delay; keep it below 0.5)\n"
        "  no STB_GNU_UNIQUE symbol: a reload unmaps the old code\n",
        kCycles, robot.config.name.c_str(), worst_us, first_step, worst_a, worst_joint + 1);
  if (first_step > robot.config.torque_rate_limit * in.dt)
    std::printf(
        "  warning: the first output is %.3g N·m from the torque holding the arm (more than the %.3g N·m "
        "per cycle the rate limit passes): start() does not seed from the measured state\n",
        first_step, robot.config.torque_rate_limit * in.dt);
  if (const std::string w = damping_warning(damping, in.dt, "at the default parameters"); !w.empty())
    std::printf("  warning: %s\n", w.c_str());
  std::printf("ok\n");
  return 0;
}

}  // namespace torquelab::cli
