#include "sim/can/joint_plant.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace torquelab::can::emulator {

Integrator1Dof::Integrator1Dof(double inertia, double damping, double q0, double v0)
    : inertia_(inertia), damping_(damping), q_(q0), v_(v0) {
  if (!(inertia > 0.0) || !std::isfinite(inertia))
    throw std::invalid_argument("Integrator1Dof: inertia must be > 0 and finite, got " + std::to_string(inertia));
  if (!(damping >= 0.0) || !std::isfinite(damping))
    throw std::invalid_argument("Integrator1Dof: damping must be ≥ 0 and finite, got " + std::to_string(damping));
  if (!std::isfinite(q0) || !std::isfinite(v0))
    throw std::invalid_argument("Integrator1Dof: initial state must be finite");
}

void Integrator1Dof::advance(double dt) {
  if (!(dt > 0.0)) return;
  const double tau = std::isfinite(tau_) ? tau_ : 0.0;
  if (damping_ == 0.0) {
    const double a = tau / inertia_;
    q_ += v_ * dt + 0.5 * a * dt * dt;
    v_ += a * dt;
    return;
  }
  const double v_inf = tau / damping_;
  const double decay = std::exp(-damping_ * dt / inertia_);
  q_ += v_inf * dt + (v_ - v_inf) * (inertia_ / damping_) * (1.0 - decay);
  v_ = v_inf + (v_ - v_inf) * decay;
}

}  // namespace torquelab::can::emulator
