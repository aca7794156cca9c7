// The physical joint behind an emulated drive. The drive commands a joint-side torque once per
// SYNC and reads the joint's state back; the plant advances by the drive's interpolation
// period (0x60C2) at each SYNC. Units SI, joint side: rad, rad/s, N·m.
//
// A multi-joint plant (the Simbody plant of sim/) backs several drives through one adapter per
// joint; every drive of a bus calls advance() once per SYNC with the same dt, so such an
// adapter steps the shared system when the last of its joints has called advance().
#pragma once

namespace torquelab::can::emulator {

class JointPlant {
 public:
  virtual ~JointPlant() = default;
  /// Joint torque applied from now on, N·m.
  virtual void set_torque(double tau_Nm) = 0;
  /// The torque being applied (after any limit the plant enforces), N·m.
  virtual double torque() const = 0;
  virtual double position() const = 0;  // rad
  virtual double velocity() const = 0;  // rad/s
  /// Advances the joint by dt seconds under the applied torque. Pre: dt ≥ 0.
  virtual void advance(double dt_s) = 0;
};

/// One rotational degree of freedom I·q̈ = τ − b·q̇, integrated in closed form over each step
/// (constant τ within a step), so the result does not depend on the step size:
///   b = 0:  q̇ += (τ/I)·dt,  q += q̇₀·dt + ½(τ/I)·dt²
///   b > 0:  q̇ → τ/b + (q̇₀ − τ/b)·e^(−b·dt/I),  q += (τ/b)·dt + (q̇₀ − τ/b)·(I/b)·(1 − e^(−b·dt/I))
class Integrator1Dof final : public JointPlant {
 public:
  /// Throws std::invalid_argument for inertia ≤ 0, damping < 0 or non-finite values.
  Integrator1Dof(double inertia_kgm2, double damping_Nms_per_rad, double q0 = 0.0, double v0 = 0.0);

  void set_torque(double tau_Nm) override { tau_ = tau_Nm; }
  double torque() const override { return tau_; }
  double position() const override { return q_; }
  double velocity() const override { return v_; }
  void advance(double dt_s) override;

 private:
  double inertia_, damping_;
  double q_, v_;
  double tau_ = 0.0;
};

}  // namespace torquelab::can::emulator
