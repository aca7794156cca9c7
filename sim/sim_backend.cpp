#include "sim/sim_backend.h"

#include <algorithm>
#include <cmath>
#include <exception>

namespace torquelab::sim {

class SimDrive : public hal::Drive {
 public:
  SimDrive(const JointLimits& limits, double max_step) : limits_(limits), max_step_(max_step) {}

  const std::string& name() const override { return limits_.name; }
  hal::DriveState state() const override { return state_; }
  int32_t fault_code() const override { return fault_code_; }
  void enable() override {
    if (state_ != hal::DriveState::Fault) state_ = hal::DriveState::Enabled;
  }
  void disable() override {
    state_ = hal::DriveState::Disabled;
    fault_code_ = 0;
  }
  void quick_stop() override {
    if (state_ == hal::DriveState::Enabled) state_ = hal::DriveState::QuickStop;
  }
  hal::JointSample read() const override { return sample_; }
  void write_torque(double torque) override { staged_ = torque; }

  void fault(int32_t code) {
    state_ = hal::DriveState::Fault;
    fault_code_ = code;
  }
  /// The torque this drive puts on the joint this cycle; sets *brake for the other states.
  double output(bool* brake) {
    if (state_ == hal::DriveState::Enabled && !std::isfinite(staged_)) fault(SimBackend::kFaultNonFiniteTorque);
    *brake = state_ != hal::DriveState::Enabled;
    if (*brake) {
      applied_ = 0;
      braked_ = true;
      return 0;
    }
    double tau = staged_;
    if (max_step_ > 0) {
      tau = std::clamp(tau, -limits_.torque, limits_.torque);
      // Brake release pre-loads the first commanded torque (as drives do, so the arm does
      // not sag while the torque ramps up); the rate limit applies from then on.
      if (!braked_) tau = std::clamp(tau, applied_ - max_step_, applied_ + max_step_);
    }
    braked_ = false;
    applied_ = tau;
    return tau;
  }
  /// `measured`: the joint torque sensor's reading of the torque acting (Plant::measured_torque);
  /// a braked joint's motor is off.
  void sample(double q, double qd, double measured) { sample_ = {q, qd, braked_ ? applied_ : measured}; }

 private:
  JointLimits limits_;
  double max_step_;  // N·m per cycle, 0 = no firmware limits
  hal::DriveState state_ = hal::DriveState::Disabled;
  int32_t fault_code_ = 0;
  double staged_ = 0, applied_ = 0;
  bool braked_ = true;
  hal::JointSample sample_;
};

class SimFtSensor : public hal::ForceTorqueSensor {
 public:
  explicit SimFtSensor(Plant& plant) : plant_(plant) {}
  const std::string& frame() const override { return plant_.sensor_frame(); }
  hal::WrenchSample read() const override { return sample_; }
  void tare() override { plant_.tare(); }
  void sample() {
    const WrenchReading w = plant_.ft();
    sample_.force = w.force;
    sample_.torque = w.torque;
    const bool finite = std::all_of(w.force.begin(), w.force.end(), [](double v) { return std::isfinite(v); }) &&
                        std::all_of(w.torque.begin(), w.torque.end(), [](double v) { return std::isfinite(v); });
    sample_.status = finite ? hal::FtStatus::Ok : hal::FtStatus::Fault;
  }

 private:
  Plant& plant_;
  hal::WrenchSample sample_;
};

SimBackend::SimBackend(const RobotDescription& robot, const SimBackendOptions& options)
    : plant_(robot, options.plant), options_(options) {
  const int n = plant_.num_joints();
  const double max_step = options.drive_limits ? robot.config.torque_rate_limit * plant_.dt() : 0.0;
  for (int i = 0; i < n; ++i) drives_.push_back(std::make_unique<SimDrive>(robot.config.joints[i], max_step));
  if (plant_.has_ft_sensor()) sensor_ = std::make_unique<SimFtSensor>(plant_);
  q_.assign(n, 0);
  qd_.assign(n, 0);
  tau_.assign(n, 0);
  tau_meas_.assign(n, 0);
  brakes_ = std::make_unique<bool[]>(n);
  for (int i = 0; i < n; ++i) brakes_[i] = true;
  plant_.set_brakes(brakes_.get());  // drives come up disabled: brakes on
  read();
}

SimBackend::~SimBackend() = default;

std::vector<hal::Drive*> SimBackend::drives() {
  std::vector<hal::Drive*> d;
  for (auto& p : drives_) d.push_back(p.get());
  return d;
}

hal::ForceTorqueSensor* SimBackend::ft_sensor() { return sensor_.get(); }

void SimBackend::read() {
  step_pending();
  plant_.joint_state(q_.data(), qd_.data());
  if (plant_.encoder_resolution() > 0) {
    const double t = plant_.time(), h = plant_.dt();
    if (t == t_prev_) {  // no step since the last sample: the same difference
      for (size_t i = 0; i < q_.size(); ++i) qd_[i] = drives_[i]->read().velocity;
    } else {
      if (t_prev_ >= 0 && std::abs(t - t_prev_ - h) < 1e-6 * h)
        for (size_t i = 0; i < q_.size(); ++i) qd_[i] = (q_[i] - q_prev_[i]) / h;
      q_prev_ = q_;
      t_prev_ = t;
    }
  }
  plant_.measured_torque(tau_meas_.data());
  for (size_t i = 0; i < drives_.size(); ++i) drives_[i]->sample(q_[i], qd_[i], tau_meas_[i]);
  if (sensor_) sensor_->sample();
}

void SimBackend::write() {
  const int n = static_cast<int>(drives_.size());
  for (int i = 0; i < n; ++i) tau_[i] = drives_[i]->output(&brakes_[i]);
  pending_ = true;
}

void SimBackend::step_pending() {
  if (!pending_) return;
  pending_ = false;
  try {
    plant_.set_brakes(brakes_.get());
    plant_.set_torque(tau_.data());
    plant_.step();
  } catch (const std::exception& e) {  // a simulation failure is a drive fault, reported
    last_error_ = e.what();
    for (auto& d : drives_) d->fault(kFaultPlant);
  }
}

}  // namespace torquelab::sim
