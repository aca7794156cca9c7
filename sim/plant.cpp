// Simbody-only translation unit (no Eigen): -UNDEBUG, C++17 (torquelab_simbody_target).
#include "sim/plant.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "robots/description/simbody_arm.h"

namespace torquelab::sim {
namespace {

constexpr double kMinTransitionVelocity = 0.01;  // m/s, see plant.h (reference §7.2)
// RK3's real-axis stability limit is ≈ 2.5; keep h·(decay rate) at most 2.
constexpr double kMaxDecayStep = 2.0;

[[noreturn]] void config_error(const RobotDescription& robot, const std::string& what) {
  throw RobotConfigError(robot.config.config_file.string() + ": " + what);
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

/// Smooth Coulomb friction with a Stribeck rise at low speed on every actuated joint:
/// τ_i = −(F_c + F_s·exp(−(q̇_i/v_s)²)) · tanh(q̇_i / v_f).
class TanhFriction : public SimTK::Force::Custom::Implementation {
 public:
  TanhFriction(std::vector<SimTK::MobilizedBody::Pin> joints, double amplitude, double velocity, double stribeck,
               double stribeck_velocity)
      : joints_(std::move(joints)),
        amplitude_(amplitude),
        velocity_(velocity),
        stribeck_(stribeck),
        stribeck_velocity_(stribeck_velocity) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&, SimTK::Vector_<SimTK::Vec3>&,
                 SimTK::Vector& mobility_forces) const override {
    for (const auto& j : joints_) {
      if (j.isLocked(s)) continue;
      const double v = j.getOneU(s, 0), x = v / stribeck_velocity_;
      const double level = amplitude_ + stribeck_ * std::exp(-x * x);
      j.applyOneMobilityForce(s, 0, -level * std::tanh(v / velocity_), mobility_forces);
    }
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  std::vector<SimTK::MobilizedBody::Pin> joints_;
  double amplitude_, velocity_, stribeck_, stribeck_velocity_;
};

/// Motor torque ripple: the torque the drive makes is the commanded one times
/// (1 + a·sin(P·q_i)), P periods per joint revolution; this force adds a·τ_i·sin(P·q_i), evaluated
/// at every integrator stage (q changes within a step).
class TorqueRipple : public SimTK::Force::Custom::Implementation {
 public:
  TorqueRipple(std::vector<SimTK::MobilizedBody::Pin> joints, const SimTK::Vector* tau, double share, double periods)
      : joints_(std::move(joints)), tau_(tau), share_(share), periods_(periods) {}
  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&, SimTK::Vector_<SimTK::Vec3>&,
                 SimTK::Vector& mobility_forces) const override {
    for (size_t i = 0; i < joints_.size(); ++i) {
      const auto& j = joints_[i];
      if (j.isLocked(s)) continue;
      j.applyOneMobilityForce(s, 0, share_ * (*tau_)[static_cast<int>(i)] * std::sin(periods_ * j.getOneQ(s, 0)),
                              mobility_forces);
    }
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  std::vector<SimTK::MobilizedBody::Pin> joints_;
  const SimTK::Vector* tau_;
  double share_, periods_;
};

}  // namespace

struct Plant::Impl {
  RobotDescription robot;
  PlantOptions options;
  bool ideal = false;
  int n = 0;

  simbody::Arm arm;
  SimTK::ContactTrackerSubsystem tracker{arm.system};
  SimTK::CompliantContactSubsystem contact{arm.system, tracker};
  SimTK::Force::DiscreteForces discrete{arm.forces, arm.matter};
  std::unique_ptr<SimTK::Integrator> integ;
  long step_count = 0;
  bool variable_steps = false;  // step_for() was used: time is no longer step_count · dt

  SimTK::MobilizedBodyIndex tip_body;
  SimTK::Vec3 tip_in_body;
  bool table = false;

  // F/T sensor: the tool Weld body and the sensor frame.
  bool has_sensor = false;
  SimTK::MobilizedBodyIndex tool_body;
  SimTK::MobilizedBodyIndex sensor_body;
  SimTK::Transform X_BS;                // sensor frame on its body
  std::array<double, 6> bias{};         // configured bias, N, N·m
  std::array<double, 6> tare_offset{};  // subtracted from every reading
  double noise_sigma = 0;               // N (torques 0.1 × this)
  std::mt19937_64 rng;
  std::normal_distribution<double> normal{0.0, 1.0};
  std::array<double, 6> noise{};  // this step's sample
  double drift_sigma = 0;         // N/√s (torques 0.1 × this): the bias's random walk
  std::array<double, 6> drift{};  // its value now
  double drift_t = 0;             // the time it was last advanced to

  double torque_resolution = 0;  // N·m, commands rounded to it
  int command_delay = 0;         // steps
  SimTK::Vector pending;         // command_delay 1: the torque set last, acting from the next step
  std::vector<bool> just_released;  // the joint's brake opened since the last set_torque

  double encoder_resolution = 0;
  double torque_noise_sigma = 0;        // N·m: the joint torque sensors' white noise
  std::mt19937_64 torque_rng;           // its own stream (the F/T noise's stays as it was)
  std::normal_distribution<double> torque_normal{0.0, 1.0};  // its own (a distribution caches a draw)
  std::vector<double> torque_noise;     // this step's sample per joint
  SimTK::Vector tau;  // applied, preallocated
  std::vector<bool> brakes;
  std::vector<double> stop_stiffness;  // N·m/rad per joint, as used

  void initialize(SimTK::State s);
  void draw_noise();
  std::array<double, 6> physical_wrench() const;  // noise- and bias-free, sensor frame
};

void Plant::Impl::initialize(SimTK::State s) {
  s.setTime(0);
  step_count = 0;
  integ->initialize(s);
  // The first stepTo after initialize() returns StartOfContinuousInterval without advancing;
  // without this call the first control interval would silently be 2·dt.
  integ->stepTo(0.0);
  drift_t = 0;
  draw_noise();
}

void Plant::Impl::draw_noise() {
  for (size_t i = 0; i < torque_noise.size() && torque_noise_sigma > 0; ++i)
    torque_noise[i] = torque_normal(torque_rng) * torque_noise_sigma;
  if (noise_sigma > 0)
    for (int i = 0; i < 6; ++i) noise[i] = normal(rng) * noise_sigma * (i < 3 ? 1.0 : 0.1);
  const double t = integ->getTime();
  if (drift_sigma > 0 && t > drift_t) {  // an increment for the time since the last: Var = σ²·t
    const double root_dt = std::sqrt(t - drift_t);
    for (int i = 0; i < 6; ++i) drift[i] += normal(rng) * drift_sigma * root_dt * (i < 3 ? 1.0 : 0.1);
  }
  drift_t = t;
}

std::array<double, 6> Plant::Impl::physical_wrench() const {
  const SimTK::State& s = integ->getState();
  arm.system.realize(s, SimTK::Stage::Acceleration);
  const SimTK::MobilizedBody& tool = arm.matter.getMobilizedBody(tool_body);
  // Reaction on the tool at its M frame origin, in Ground, [moment; force]. The tool exerts
  // the opposite on the flange; shift that wrench to the sensor origin and re-express it.
  const SimTK::SpatialVec R = tool.findMobilizerReactionOnBodyAtMInGround(s);
  const SimTK::Vec3 p_M = tool.getBodyTransform(s) * tool.getOutboardFrame(s).p();
  const SimTK::Transform X_GS = arm.matter.getMobilizedBody(sensor_body).getBodyTransform(s) * X_BS;
  const SimTK::Vec3 f_G = -R[1];
  const SimTK::Vec3 m_G = -R[0] + SimTK::cross(p_M - X_GS.p(), f_G);
  const SimTK::Vec3 f_S = ~X_GS.R() * f_G, m_S = ~X_GS.R() * m_G;
  return {f_S[0], f_S[1], f_S[2], m_S[0], m_S[1], m_S[2]};
}

namespace {

/// The plant's bodies made to differ from the model every controller uses (robot.yaml sim:
/// payload, inertia_error): before realizeTopology. The F/T sensor reads a payload outboard of it,
/// as it would a real one (the weld's reaction carries every mass beyond the sensor).
void apply_model_error(const RobotDescription& robot, const SimConfig& sc, simbody::Arm& arm) {
  if (sc.inertia_error > 0) {
    int k = 0;  // bodies with mass, base to tip (build order)
    for (int b = 1; b < arm.matter.getNumBodies(); ++b) {
      SimTK::MobilizedBody& mb = arm.matter.updMobilizedBody(SimTK::MobilizedBodyIndex(b));
      const SimTK::MassProperties mp = mb.getDefaultMassProperties();
      const double f = (++k % 2 == 1) ? 1 + sc.inertia_error : 1 - sc.inertia_error;
      // About the body origin: I_o = I_com + m·shift, both × f with the centre of mass kept.
      mb.setDefaultMassProperties(SimTK::MassProperties(mp.getMass() * f, mp.getMassCenter(), mp.getInertia() * f));
    }
  }
  if (sc.payload > 0) {
    const simbody::FrameOnBody& tip = arm.frame(robot.config.tip_frame);
    if (tip.body == SimTK::GroundIndex)
      config_error(robot, "sim.payload: tip_frame '" + robot.config.tip_frame + "' is fixed to the base");
    SimTK::MobilizedBody& mb = arm.matter.updMobilizedBody(tip.body);
    const SimTK::MassProperties mp = mb.getDefaultMassProperties();
    const SimTK::Vec3 p = tip.X_BF.p();
    const double mass = mp.getMass() + sc.payload;
    const SimTK::Vec3 com = (mp.getMass() * mp.getMassCenter() + sc.payload * p) / mass;
    mb.setDefaultMassProperties(
        SimTK::MassProperties(mass, com, mp.getInertia() + SimTK::Inertia::pointMassAt(p, sc.payload)));
  }
}

SimConfig plant_config(const SimConfig& yaml, const PlantOptions& options) {
  SimConfig sc = options.ideal || yaml.ideal ? ideal_sim(yaml) : yaml;
  if (!options.drive_command) {
    sc.torque_resolution = 0;
    sc.command_delay = 0;
  }
  if (!options.model_error) {
    sc.payload = 0;
    sc.inertia_error = 0;
    sc.friction_scale = 1;
  }
  sc.joint_damping *= sc.friction_scale;
  sc.coulomb_friction *= sc.friction_scale;
  sc.stribeck_friction *= sc.friction_scale;
  return sc;
}

}  // namespace

Plant::Plant(const RobotDescription& robot, const PlantOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.robot = robot;
  m.options = options;
  const SimConfig sc = plant_config(robot.config.sim, options);
  m.ideal = sc.ideal;
  if (!(options.dt > 0) || !std::isfinite(options.dt))
    config_error(robot, "plant time step dt = " + num(options.dt) + " s, expected > 0");

  simbody::build_arm(robot, m.arm);
  apply_model_error(robot, sc, m.arm);
  m.n = static_cast<int>(m.arm.joints.size());

  // Explicit fixed-step stability needs the joint-local force laws to be slow compared with
  // dt on the lightest joint (iiwa joint 7: M⁻¹₇₇ ≈ 864 /(kg·m²) without rotor inertia). The
  // effective inverse inertia of joint i is (M⁻¹)_ii at the start pose (home).
  const std::vector<double> inv_inertia = [&] {
    simbody::Arm probe;
    simbody::build_arm(robot, probe);
    apply_model_error(robot, sc, probe);
    probe.system.realizeTopology();
    SimTK::State s = probe.system.getDefaultState();
    const std::vector<double>& home = robot.config.home;
    for (int i = 0; i < m.n; ++i) probe.joints[i].setOneQ(s, 0, static_cast<int>(home.size()) == m.n ? home[i] : 0.0);
    probe.system.realize(s, SimTK::Stage::Position);
    SimTK::Matrix Minv;
    probe.matter.calcMInv(s, Minv);
    std::vector<double> d(m.n);
    for (int i = 0; i < m.n; ++i) d[i] = Minv(i, i);
    return d;
  }();
  const double h = options.dt;
  m.stop_stiffness.assign(m.n, 0.0);
  for (int i = 0; i < m.n; ++i) {
    const auto& pin = m.arm.joints[i];
    const JointLimits& lim = robot.config.joints[i];
    // A viscous law −b·q̇ decays at rate b·M⁻¹_ii: keep h·rate ≤ kMaxDecayStep.
    auto check_rate = [&](double b, const std::string& what) {
      if (h * b * inv_inertia[i] > kMaxDecayStep)
        config_error(robot, what + " on joint '" + lim.name + "' (inverse inertia " + num(inv_inertia[i]) +
                                " 1/(kg·m²)) is numerically unstable at dt = " + num(h) +
                                " s: the equivalent damping must stay below " +
                                num(kMaxDecayStep / (h * inv_inertia[i])) + " N·m·s/rad");
    };
    if (options.damping && sc.joint_damping > 0) {
      check_rate(sc.joint_damping, "sim.joint_damping = " + num(sc.joint_damping) + " N·m·s/rad");
      SimTK::Force::MobilityLinearDamper(m.arm.forces, pin, SimTK::MobilizerUIndex(0), sc.joint_damping);
    }
    if (options.friction && sc.coulomb_friction > 0)
      check_rate(sc.coulomb_friction / sc.friction_velocity,
                 "sim.coulomb_friction = " + num(sc.coulomb_friction) +
                     " N·m with sim.friction_velocity = " + num(sc.friction_velocity) + " rad/s (slope " +
                     num(sc.coulomb_friction / sc.friction_velocity) + " N·m·s/rad)");
    if (options.joint_stops) {
      if (!(sc.stop_stiffness > 0) || sc.stop_dissipation < 0)
        config_error(robot, "sim.stop_stiffness = " + num(sc.stop_stiffness) + ", sim.stop_dissipation = " +
                                num(sc.stop_dissipation) + ": expected stiffness > 0, dissipation >= 0");
      // The stop is a spring of natural frequency ω = √(k·M⁻¹_ii); RK3 at a fixed step is
      // stable for h·ω up to ≈ 1.7. Cap k so that h·ω ≤ 1 on light joints (documented in
      // plant.h; stop_stiffness(i) reports the value used).
      m.stop_stiffness[i] = std::min(sc.stop_stiffness, 1.0 / (h * h * inv_inertia[i]));
      SimTK::Force::MobilityLinearStop(m.arm.forces, pin, SimTK::MobilizerQIndex(0), m.stop_stiffness[i],
                                       sc.stop_dissipation, lim.position_min, lim.position_max);
    }
  }
  if (options.friction && (sc.coulomb_friction > 0 || sc.stribeck_friction > 0)) {
    // The law's steepest slope is at rest: (F_c + F_s) / v_f.
    for (int i = 0; i < m.n && sc.stribeck_friction > 0; ++i)
      if (h * (sc.coulomb_friction + sc.stribeck_friction) / sc.friction_velocity * inv_inertia[i] > kMaxDecayStep)
        config_error(robot, "sim.coulomb_friction + sim.stribeck_friction = " +
                                num(sc.coulomb_friction + sc.stribeck_friction) + " N·m with sim.friction_velocity " +
                                num(sc.friction_velocity) + " rad/s is numerically unstable on joint '" +
                                robot.config.joints[i].name + "' at dt = " + num(h) + " s");
    SimTK::Force::Custom(m.arm.forces, new TanhFriction(m.arm.joints, sc.coulomb_friction, sc.friction_velocity,
                                                        sc.stribeck_friction, sc.stribeck_velocity));
  }
  if (options.actuator_effects && sc.torque_ripple > 0)
    SimTK::Force::Custom(m.arm.forces, new TorqueRipple(m.arm.joints, &m.tau, sc.torque_ripple, sc.ripple_periods));
  if (options.actuator_effects) {
    m.torque_resolution = sc.torque_resolution;
    m.command_delay = sc.command_delay;
  }

  const simbody::FrameOnBody& tip = m.arm.frame(robot.config.tip_frame);
  m.tip_body = tip.body;
  m.tip_in_body = tip.X_BF.p();

  m.table = options.table && sc.table.enabled;
  if (m.table) {
    const TableConfig& t = sc.table;
    if (t.transition_velocity < kMinTransitionVelocity)
      config_error(robot, "sim.table.transition_velocity = " + num(t.transition_velocity) +
                              " m/s, expected >= " + num(kMinTransitionVelocity) +
                              " m/s (smaller values make friction chatter at fixed steps)");
    if (t.dissipation < 0) config_error(robot, "sim.table.dissipation = " + num(t.dissipation) + ", expected >= 0");
    if (t.static_friction < 0 || t.dynamic_friction < 0)
      config_error(robot, "sim.table friction coefficients " + num(t.static_friction) + ", " + num(t.dynamic_friction) +
                              ": expected >= 0");
    if (tip.body == SimTK::GroundIndex)
      config_error(robot, "tip_frame '" + robot.config.tip_frame + "' is fixed to the base: it cannot touch the table");
    const SimTK::ContactMaterial material(t.stiffness, t.dissipation, t.static_friction, t.dynamic_friction, 0.0);
    // HalfSpace fills x > 0 of its frame; Rotation(π/2, Y) maps +x to Ground −z: solid below.
    m.arm.matter.Ground().updBody().addContactSurface(
        SimTK::Transform(SimTK::Rotation(SimTK::Pi / 2, SimTK::YAxis), SimTK::Vec3(0, 0, t.height)),
        SimTK::ContactSurface(SimTK::ContactGeometry::HalfSpace(), material));
    m.arm.matter.updMobilizedBody(tip.body).updBody().addContactSurface(
        SimTK::Transform(tip.X_BF.p()), SimTK::ContactSurface(SimTK::ContactGeometry::Sphere(sc.tip_radius), material));
    m.contact.setTransitionVelocity(t.transition_velocity);
  }

  m.has_sensor = robot.config.has_ft_sensor();
  if (m.has_sensor) {
    const std::string& tool_name = robot.config.tool_frame;
    if (tool_name.empty())
      config_error(robot,
                   "sensor_frame '" + robot.config.sensor_frame + "' needs a tool_frame (the body welded to it)");
    const simbody::FrameOnBody& tool = m.arm.frame(tool_name);
    const SimTK::MobilizedBody& tool_mb = m.arm.matter.getMobilizedBody(tool.body);
    // A massive link on a fixed joint is its own Weld body with the link frame as body frame.
    if (tool.body == SimTK::GroundIndex || !SimTK::MobilizedBody::Weld::isInstanceOf(tool_mb) ||
        tool.X_BF.p().norm() != 0)
      config_error(robot, "tool_frame '" + tool_name +
                              "' must be a link with mass on a fixed joint (the simulated F/T sensor reads "
                              "the reaction of its weld)");
    const simbody::FrameOnBody& sensor = m.arm.frame(robot.config.sensor_frame);
    m.tool_body = tool.body;
    m.sensor_body = sensor.body;
    m.X_BS = sensor.X_BF;
    if (options.sensor_noise) {
      m.bias = sc.ft_bias;
      m.noise_sigma = sc.ft_noise;
      m.drift_sigma = sc.ft_bias_drift;
    }
    m.rng.seed(sc.seed);
  }
  if (options.encoder_quantisation) m.encoder_resolution = sc.encoder_resolution;
  if (options.sensor_noise) m.torque_noise_sigma = sc.joint_torque_noise;
  m.torque_rng.seed(sc.seed + 0x9E3779B97F4A7C15ull);
  m.torque_noise.assign(m.arm.joints.size(), 0.0);

  m.arm.system.realizeTopology();
  SimTK::State s = m.arm.system.getDefaultState();
  for (int i = 0; i < m.n; ++i)
    if (m.arm.joints[i].getFirstUIndex(s) != SimTK::UIndex(i))
      throw std::logic_error("sim: joint " + std::to_string(i) + " is not mobility " + std::to_string(i));
  m.tau.resize(m.n);
  m.tau = 0;
  m.pending.resize(m.n);
  m.pending = 0;
  m.just_released.assign(m.n, false);
  m.brakes.assign(m.n, false);
  const std::vector<double>& home = robot.config.home;
  for (int i = 0; i < m.n; ++i) m.arm.joints[i].setOneQ(s, 0, static_cast<int>(home.size()) == m.n ? home[i] : 0.0);

  switch (options.integrator) {
    case Integrator::RungeKutta3: m.integ = std::make_unique<SimTK::RungeKutta3Integrator>(m.arm.system); break;
    case Integrator::RungeKuttaMerson:
      m.integ = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(m.arm.system);
      break;
  }
  m.integ->setFixedStepSize(options.dt);
  m.integ->setAllowInterpolation(false);
  m.initialize(s);
}

Plant::~Plant() = default;

int Plant::num_joints() const { return impl_->n; }
double Plant::dt() const { return impl_->options.dt; }
double Plant::stop_stiffness(int joint) const { return impl_->stop_stiffness.at(joint); }
double Plant::time() const { return impl_->integ->getState().getTime(); }
bool Plant::has_ft_sensor() const { return impl_->has_sensor; }
bool Plant::ideal() const { return impl_->ideal; }
double Plant::encoder_resolution() const { return impl_->encoder_resolution; }
const std::string& Plant::sensor_frame() const { return impl_->robot.config.sensor_frame; }

void Plant::reset(const double* q, const double* qd) {
  Impl& m = *impl_;
  SimTK::State s = m.integ->getState();
  m.tau = 0;
  m.pending = 0;
  m.drift.fill(0.0);
  m.discrete.setAllMobilityForces(s, m.tau);
  for (int i = 0; i < m.n; ++i) {
    const auto& j = m.arm.joints[i];
    if (j.isLocked(s)) j.unlock(s);
    j.setOneQ(s, 0, q[i]);
    j.setOneU(s, 0, qd[i]);
    if (m.brakes[i]) j.lock(s, SimTK::Motion::Position);
  }
  m.rng.seed(m.robot.config.sim.seed);  // a reset run repeats the noise sequence too
  m.torque_rng.seed(m.robot.config.sim.seed + 0x9E3779B97F4A7C15ull);
  m.torque_normal.reset();
  m.normal.reset();
  m.initialize(s);
}

void Plant::set_torque(const double* tau) {
  Impl& m = *impl_;
  for (int i = 0; i < m.n; ++i) {
    if (!std::isfinite(tau[i]))
      throw std::invalid_argument("sim: non-finite torque " + num(tau[i]) + " for joint '" +
                                  m.robot.config.joints[i].name + "'");
  }
  for (int i = 0; i < m.n; ++i) {
    const double r = m.torque_resolution;
    const double made = r > 0 ? std::round(tau[i] / r) * r : tau[i];  // the drive's torque step
    if (m.command_delay == 1) {
      // Last call's torque acts now, this one from the next step; but a brake that opens
      // pre-loads the first command (a drive releases its brake with the torque on, so the
      // arm does not fall for the delay's step).
      m.tau[i] = m.just_released[i] ? made : m.pending[i];
      m.pending[i] = made;
      m.just_released[i] = false;
    } else {
      m.tau[i] = made;
    }
  }
  // A discrete-variable change: invalidates Dynamics, so the next step recomputes forces.
  m.discrete.setAllMobilityForces(m.integ->updAdvancedState(), m.tau);
}

void Plant::set_brakes(const bool* engaged) {
  Impl& m = *impl_;
  bool changed = false;
  for (int i = 0; i < m.n; ++i) changed |= (engaged[i] != m.brakes[i]);
  if (!changed) return;
  // Locking is an Instance-stage change: restart the integrator from the current state,
  // keeping the time and step count.
  SimTK::State s = m.integ->getState();
  for (int i = 0; i < m.n; ++i) {
    m.brakes[i] = engaged[i];
    const auto& j = m.arm.joints[i];
    if (engaged[i] && !j.isLocked(s)) j.lock(s, SimTK::Motion::Position);
    if (!engaged[i] && j.isLocked(s)) {
      j.unlock(s);
      m.just_released[i] = true;
    }
  }
  const long k = m.step_count;
  const double t = s.getTime();
  m.integ->initialize(s);
  m.integ->stepTo(t);
  m.step_count = k;
}

void Plant::step_for(double h) {
  Impl& m = *impl_;
  if (!(h > 0)) return;
  m.variable_steps = true;
  const int n = static_cast<int>(std::ceil(h / (1.5 * m.options.dt)));
  const double sub = h / n;
  m.integ->setFixedStepSize(sub);
  for (int k = 0; k < n; ++k) {
    const double target = m.integ->getTime() + sub;
    for (int attempt = 0; attempt < 4 && m.integ->getTime() < target * (1 - 1e-15); ++attempt) m.integ->stepTo(target);
    if (!(m.integ->getTime() >= target * (1 - 1e-12)))
      throw std::runtime_error("sim: integrator did not reach t = " + num(target) + " s (stopped at " +
                               num(m.integ->getTime()) + " s)");
    ++m.step_count;
  }
  m.integ->setFixedStepSize(m.options.dt);
  const SimTK::Vector& y = m.integ->getState().getY();
  for (int i = 0; i < y.size(); ++i)
    if (!std::isfinite(y[i]))
      throw std::runtime_error("sim: state became non-finite at t = " + num(m.integ->getTime()) + " s");
  m.draw_noise();
}

void Plant::step() {
  Impl& m = *impl_;
  if (m.variable_steps) throw std::logic_error("sim: Plant::step() after step_for(): time is no longer steps · dt");
  const double target = static_cast<double>(m.step_count + 1) * m.options.dt;
  for (int attempt = 0; attempt < 4 && m.integ->getTime() < target; ++attempt) m.integ->stepTo(target);
  if (!(m.integ->getTime() >= target))
    throw std::runtime_error("sim: integrator did not reach t = " + num(target) + " s (stopped at " +
                             num(m.integ->getTime()) + " s)");
  const SimTK::Vector& y = m.integ->getState().getY();
  for (int i = 0; i < y.size(); ++i)
    if (!std::isfinite(y[i])) throw std::runtime_error("sim: state became non-finite at t = " + num(target) + " s");
  ++m.step_count;
  m.draw_noise();
}

void Plant::joint_state(double* q, double* qd) const {
  true_joint_state(q, qd);
  const double res = impl_->encoder_resolution;
  if (res > 0)
    for (int i = 0; i < impl_->n; ++i) q[i] = std::round(q[i] / res) * res;
}

void Plant::true_joint_state(double* q, double* qd) const {
  const Impl& m = *impl_;
  const SimTK::State& s = m.integ->getState();
  for (int i = 0; i < m.n; ++i) {
    q[i] = m.arm.joints[i].getOneQ(s, 0);
    qd[i] = m.arm.joints[i].getOneU(s, 0);
  }
}

void Plant::applied_torque(double* tau) const {
  for (int i = 0; i < impl_->n; ++i) tau[i] = impl_->tau[i];
}

void Plant::measured_torque(double* tau) const {
  const Impl& m = *impl_;
  for (int i = 0; i < m.n; ++i) tau[i] = m.tau[i] + (m.torque_noise_sigma > 0 ? m.torque_noise[i] : 0.0);
}

WrenchReading Plant::ft() const {
  const Impl& m = *impl_;
  WrenchReading r;
  if (!m.has_sensor) return r;
  const std::array<double, 6> w = m.physical_wrench();
  for (int i = 0; i < 3; ++i) {
    r.force[i] = w[i] + m.bias[i] + m.drift[i] - m.tare_offset[i] + m.noise[i];
    r.torque[i] = w[3 + i] + m.bias[3 + i] + m.drift[3 + i] - m.tare_offset[3 + i] + m.noise[3 + i];
  }
  return r;
}

void Plant::tare() {
  Impl& m = *impl_;
  if (!m.has_sensor) return;
  const std::array<double, 6> w = m.physical_wrench();
  for (int i = 0; i < 6; ++i) m.tare_offset[i] = w[i] + m.bias[i] + m.drift[i];
}

double Plant::kinetic_energy() const {
  const SimTK::State& s = impl_->integ->getState();
  impl_->arm.system.realize(s, SimTK::Stage::Velocity);
  return impl_->arm.matter.calcKineticEnergy(s);
}

double Plant::potential_energy() const {
  const SimTK::State& s = impl_->integ->getState();
  impl_->arm.system.realize(s, SimTK::Stage::Position);
  return impl_->arm.gravity.getPotentialEnergy(s);
}

std::array<double, 3> Plant::tip_position() const {
  const Impl& m = *impl_;
  const SimTK::State& s = m.integ->getState();
  m.arm.system.realize(s, SimTK::Stage::Position);
  const SimTK::Vec3 p = m.arm.matter.getMobilizedBody(m.tip_body).getBodyTransform(s) * m.tip_in_body;
  return {p[0], p[1], p[2]};
}

std::array<double, 3> Plant::contact_force() const {
  const Impl& m = *impl_;
  std::array<double, 3> f{0, 0, 0};
  if (!m.table) return f;
  const SimTK::State& s = m.integ->getState();
  m.arm.system.realize(s, SimTK::Stage::Dynamics);
  const SimTK::ContactSnapshot& active = m.tracker.getActiveContacts(s);
  for (int i = 0; i < m.contact.getNumContactForces(s); ++i) {
    const SimTK::ContactForce& cf = m.contact.getContactForce(s, i);
    const SimTK::Contact& c = active.getContactById(cf.getContactId());
    // Force on surface 2; flip it if surface 2 is the table (Ground).
    const bool tool_is_2 = m.tracker.getMobilizedBody(c.getSurface2()).getMobilizedBodyIndex() == m.tip_body;
    const SimTK::Vec3 f2 = cf.getForceOnSurface2()[1];
    const SimTK::Vec3 on_tool = tool_is_2 ? f2 : SimTK::Vec3(-f2);
    for (int r = 0; r < 3; ++r) f[r] += on_tool[r];
  }
  return f;
}

bool Plant::in_contact() const {
  const Impl& m = *impl_;
  if (!m.table) return false;
  const SimTK::State& s = m.integ->getState();
  m.arm.system.realize(s, SimTK::Stage::Dynamics);
  return m.contact.getNumContactForces(s) > 0;
}

std::array<double, 9> Plant::sensor_rotation() const {
  const Impl& m = *impl_;
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (!m.has_sensor) return R;
  const SimTK::State& s = m.integ->getState();
  m.arm.system.realize(s, SimTK::Stage::Position);
  const SimTK::Rotation R_GS = m.arm.matter.getMobilizedBody(m.sensor_body).getBodyTransform(s).R() * m.X_BS.R();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R[3 * r + c] = R_GS[r][c];
  return R;
}

std::array<double, 3> Plant::sensor_position() const {
  const Impl& m = *impl_;
  if (!m.has_sensor) return {0, 0, 0};
  const SimTK::State& s = m.integ->getState();
  m.arm.system.realize(s, SimTK::Stage::Position);
  const SimTK::Vec3 p = (m.arm.matter.getMobilizedBody(m.sensor_body).getBodyTransform(s) * m.X_BS).p();
  return {p[0], p[1], p[2]};
}

}  // namespace torquelab::sim
