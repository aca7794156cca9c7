// Model-based joint velocity observer (issue 21, prototype, off by default).
//
// Per joint a third-order observer on the measured position, state (q̂, q̂̇, d̂): d̂ is the
// acceleration the model does not explain (friction, payload, a command delay). The prediction
// over one step h uses the model's acceleration from the torque the HAL applied over that step,
//   a = M⁻¹ (τ_applied − c − g)            (M, c, g at the previous state)
//   q̂⁻ = q̂ + h q̂̇ + h²/2 (a + d̂),   q̂̇⁻ = q̂̇ + h (a + d̂),   d̂⁻ = d̂
// and the correction with the innovation e = q_meas − q̂⁻ has the gains of the kinematic tracking
// observer of the CAN master (hal/can/master/cia402_drive.cpp), three error poles at
// p = exp(−2π f h): L1 = 1 − p³, L2 = 3(1 − p)²(1 + p)/(2h), L3 = (1 − p)³/h².
// The error dynamics are those of the kinematic observer (the input cancels in them), but the
// estimate follows every torque change at once through the model, so the bandwidth f can be low
// (the count noise passed is ~ 2(1 − p)²(2p + 1)/(1 + p)³ of the backward difference's) without
// the lag that made joint PD oscillate with the kinematic observer in real time. With an exact
// model and any torque there is no lag; with a constant model error d̂ converges to it (type 3
// in the error: no lag at constant unmodelled acceleration either).
//
// Allocation-free after resize(); plain arrays so it can be tested without a robot.
#pragma once

#include <cmath>
#include <vector>

namespace torquelab::supervisor {

class ModelVelocityObserver {
 public:
  /// bandwidth_hz > 0: the three error poles at exp(−2π f h).
  void configure(int n, double bandwidth_hz) {
    n_ = n;
    hz_ = bandwidth_hz;
    q_.assign(n, 0.0);
    qd_.assign(n, 0.0);
    d_.assign(n, 0.0);
    started_ = false;
  }
  bool configured() const { return n_ > 0 && hz_ > 0; }
  double bandwidth_hz() const { return hz_; }
  /// Restart from a measurement (first cycle, a gap in the state stream).
  void reset(const double* q, const double* qd) {
    for (int i = 0; i < n_; ++i) {
      q_[i] = q[i];
      qd_[i] = qd ? qd[i] : 0.0;
      d_[i] = 0;
    }
    started_ = true;
  }
  bool started() const { return started_; }
  /// One step of h seconds: `accel` = the model's q̈ over the step just ended (n entries, may be
  /// null: the observer is then kinematic), `q` = the position measured at its end.
  void step(double h, const double* accel, const double* q) {
    if (!started_ || !(h > 0)) {
      reset(q, nullptr);
      return;
    }
    const double p = std::exp(-2 * M_PI * hz_ * h), u = 1 - p;
    const double L1 = 1 - p * p * p, L2 = 1.5 * u * u * (1 + p) / h, L3 = u * u * u / (h * h);
    for (int i = 0; i < n_; ++i) {
      const double a = (accel ? accel[i] : 0.0) + d_[i];
      const double qp = q_[i] + h * qd_[i] + 0.5 * h * h * a;
      const double vp = qd_[i] + h * a;
      const double e = q[i] - qp;
      q_[i] = qp + L1 * e;
      qd_[i] = vp + L2 * e;
      d_[i] += L3 * e;
    }
  }
  /// The prediction alone over h seconds: a state whose position is not a new measurement (the
  /// drive's answer came late and the HAL published its previous sample again).
  void predict(double h, const double* accel) {
    if (!started_ || !(h > 0)) return;
    for (int i = 0; i < n_; ++i) {
      const double a = (accel ? accel[i] : 0.0) + d_[i];
      q_[i] += h * qd_[i] + 0.5 * h * h * a;
      qd_[i] += h * a;
    }
  }
  const double* position() const { return q_.data(); }
  const double* velocity() const { return qd_.data(); }
  const double* disturbance() const { return d_.data(); }  // rad/s², unmodelled acceleration

 private:
  int n_ = 0;
  double hz_ = 0;
  bool started_ = false;
  std::vector<double> q_, qd_, d_;
};

}  // namespace torquelab::supervisor
