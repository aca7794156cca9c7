#include "sim/can/arm/plant_joints.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace torquelab::can::emulator::arm {

class PlantJoints::Joint final : public JointPlant {
 public:
  Joint(PlantJoints& owner, int i) : owner_(owner), i_(i) {}
  void set_torque(double tau_Nm) override { owner_.tau_plant_[i_] = owner_.units_[i_].efficiency * tau_Nm; }
  double torque() const override { return owner_.tau_plant_[i_] / owner_.units_[i_].efficiency; }
  double position() const override { return owner_.q_[i_] + owner_.units_[i_].offset_rad; }
  double velocity() const override { return owner_.qd_[i_]; }
  void advance(double dt_s) override { owner_.advance_from(i_, dt_s); }

 private:
  PlantJoints& owner_;
  int i_;
};

PlantJoints::PlantJoints(const RobotDescription& robot, const sim::PlantOptions& options, std::vector<JointUnits> units)
    : plant_(std::make_unique<sim::Plant>(robot, options)), units_(std::move(units)) {
  n_ = plant_->num_joints();
  if (static_cast<int>(units_.size()) != n_)
    throw std::invalid_argument("PlantJoints: " + std::to_string(units_.size()) + " joint unit sets for a robot of " +
                                std::to_string(n_) + " joints");
  for (int i = 0; i < n_; ++i) {
    const double eta = units_[i].efficiency;
    if (!(eta > 0 && eta <= 1) || !std::isfinite(units_[i].offset_rad))
      throw std::invalid_argument("PlantJoints: joint " + std::to_string(i) + ": efficiency " + std::to_string(eta) +
                                  " not in (0, 1] or non-finite offset");
    joints_.push_back(std::make_unique<Joint>(*this, i));
  }
  enabled_.resize(n_);
  advances_.assign(n_, 0);
  enabled_steps_.assign(n_, 0);
  disabled_steps_.assign(n_, 0);
  engage_steps_.assign(n_, 0);
  brakes_ = std::make_unique<bool[]>(n_);
  for (int i = 0; i < n_; ++i) brakes_[i] = true;
  plant_->set_brakes(brakes_.get());
  tau_plant_.assign(n_, 0.0);
  q_.assign(n_, 0.0);
  qd_.assign(n_, 0.0);
  refresh();
}

PlantJoints::~PlantJoints() = default;

JointPlant& PlantJoints::joint(int i) { return *joints_.at(i); }

void PlantJoints::set_enabled_source(int i, std::function<bool()> enabled) { enabled_.at(i) = std::move(enabled); }

void PlantJoints::set_brake_engage_steps(int i, int steps) { engage_steps_.at(i) = std::max(0, steps); }

uint64_t PlantJoints::advances(int i) const { return advances_.at(i); }

bool PlantJoints::braked(int i) const { return brakes_[i]; }

void PlantJoints::reset(const double* q, const double* qd) {
  plant_->reset(q, qd);
  refresh();
}

void PlantJoints::advance_from(int i, double dt_s) {
  // advances_[i] = the plant step this joint last saw. Not yet seen the latest step: this
  // round has stepped already (a later SYNC of the round, or a joint that missed a SYNC and
  // catches up). Seen it: the first SYNC of a new round.
  if (advances_[i] >= steps_) {
    // The first SYNC of a round: the time since the previous round, less what free_step()
    // already moved the plant through (so the plant's time stays the SYNCs' time).
    const double rest = dt_s > 0 ? std::max(dt_s - free_s_, 1e-6) : dt_s;
    free_s_ = 0;
    step(rest);
  }
  advances_[i] = steps_;
}

void PlantJoints::free_step(double dt_s) {
  step(dt_s);
  free_s_ += dt_s;
  for (auto& a : advances_) a = steps_;  // the next SYNC starts a new round
}

void PlantJoints::step_round() {
  step(0.0);
  for (auto& a : advances_) a = steps_;
}

void PlantJoints::step(double dt_s) {
  bool changed = false, any_braked = false;
  for (int i = 0; i < n_; ++i) {
    const bool enabled = enabled_[i] ? enabled_[i]() : true;
    enabled_steps_[i] = enabled ? std::min(enabled_steps_[i] + 1, 2) : 0;
    disabled_steps_[i] = enabled ? 0 : disabled_steps_[i] + 1;
    // Released: stays open (the joint free) until the closing delay has passed since the drive
    // left Operation enabled; engaged: opens one step after the drive is enabled.
    const bool brake = brakes_[i] ? enabled_steps_[i] < 2 : (!enabled && disabled_steps_[i] > engage_steps_[i]);
    changed |= brake != brakes_[i];
    brakes_[i] = brake;
    any_braked |= brake;
  }
  if (changed) plant_->set_brakes(brakes_.get());
  plant_->set_torque(tau_plant_.data());
  if (dt_s > 0)
    plant_->step_for(dt_s);
  else
    plant_->step();
  ++steps_;
  released_steps_ = any_braked ? 0 : released_steps_ + 1;
  refresh();
}

void PlantJoints::refresh() { plant_->joint_state(q_.data(), qd_.data()); }

}  // namespace torquelab::can::emulator::arm
