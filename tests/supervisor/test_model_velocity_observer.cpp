// ModelVelocityObserver (controllers/supervisor/model_velocity_observer.h) against a simulated
// plant whose true q̇ is known in closed form: two coupled joints, constant inertia M, the torque
// held over each 1 ms step (so q̈ is constant over a step and q, q̇ integrate exactly), the
// position read through an encoder of one CAN count (9.6e-7 rad, docs/can.md). The estimate is
// compared with the true q̇ and with the backward difference of the same counts.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "controllers/supervisor/model_velocity_observer.h"

namespace torquelab::supervisor {
namespace {

constexpr double kH = 1e-3;        // s
constexpr double kCount = 9.6e-7;  // rad, one encoder count

struct Errors {
  double rms_observer = 0, rms_backward = 0;    // rad/s, against the true q̇
  double mean_observer = 0, mean_backward = 0;  // rad/s, signed (lag shows here)
  double final_disturbance[2] = {0, 0};
};

// M = [[2, 0.5], [0.5, 1]] kg·m², M⁻¹ = [[1, −0.5], [−0.5, 2]] / 1.75. `torque(t, i)` is the torque
// that acts; the observer is told `torque + model_error` (what it believes acted).
Errors run(double hz, double seconds, const std::function<double(double, int)>& torque, double model_error = 0,
           double settle = 0.2) {
  const double Mi[2][2] = {{1 / 1.75, -0.5 / 1.75}, {-0.5 / 1.75, 2 / 1.75}};
  double q[2] = {0.3, -0.2}, qd[2] = {0, 0};
  auto read = [](double x) { return std::round(x / kCount) * kCount; };
  double meas[2] = {read(q[0]), read(q[1])}, prev[2] = {meas[0], meas[1]};
  ModelVelocityObserver obs;
  obs.configure(2, hz);
  obs.reset(meas, qd);
  Errors e;
  int counted = 0;
  const int steps = static_cast<int>(seconds / kH);
  for (int k = 0; k < steps; ++k) {
    const double t = k * kH;
    const double tau[2] = {torque(t, 0), torque(t, 1)};
    double acc[2], model_acc[2];
    for (int i = 0; i < 2; ++i) {
      acc[i] = Mi[i][0] * tau[0] + Mi[i][1] * tau[1];
      model_acc[i] = Mi[i][0] * (tau[0] + model_error) + Mi[i][1] * (tau[1] + model_error);
    }
    for (int i = 0; i < 2; ++i) {  // exact over the step: q̈ constant
      q[i] += kH * qd[i] + 0.5 * kH * kH * acc[i];
      qd[i] += kH * acc[i];
      prev[i] = meas[i];
      meas[i] = read(q[i]);
    }
    obs.step(kH, model_acc, meas);
    if (t < settle) continue;
    for (int i = 0; i < 2; ++i) {
      const double eo = obs.velocity()[i] - qd[i], eb = (meas[i] - prev[i]) / kH - qd[i];
      e.rms_observer += eo * eo;
      e.rms_backward += eb * eb;
      e.mean_observer += eo;
      e.mean_backward += eb;
      ++counted;
    }
  }
  e.rms_observer = std::sqrt(e.rms_observer / counted);
  e.rms_backward = std::sqrt(e.rms_backward / counted);
  e.mean_observer /= counted;
  e.mean_backward /= counted;
  for (int i = 0; i < 2; ++i) e.final_disturbance[i] = obs.disturbance()[i];
  return e;
}

// A press-like torque: slow sinusoids (1.3 and 0.7 Hz) plus a 9 Hz component, a few N·m.
double press(double t, int i) {
  return i == 0 ? 3 * std::sin(2 * M_PI * 1.3 * t) + 0.5 * std::sin(2 * M_PI * 9 * t)
                : -2 * std::cos(2 * M_PI * 0.7 * t) + 0.3 * std::sin(2 * M_PI * 9 * t + 1);
}

TEST(ModelVelocityObserver, QuantisedEncoderErrorFarBelowTheBackwardDifferences) {
  // The backward difference of counts errs by about one count per cycle (c/h ≈ 1e-3 rad/s rms
  // order); the observer at 20 Hz passes 2(1 − p)²(2p + 1)/(1 + p)³ ≈ 1.2 % of the count noise's
  // power (≈ 11 % in rms): the claim here is a factor of 5 in rms with an exact model.
  const Errors e = run(20, 5, press);
  RecordProperty("rms_observer", std::to_string(e.rms_observer));
  RecordProperty("rms_backward", std::to_string(e.rms_backward));
  std::printf("rms velocity error: observer %.3g rad/s, backward difference %.3g rad/s (ratio %.1f)\n", e.rms_observer,
              e.rms_backward, e.rms_backward / e.rms_observer);
  EXPECT_GT(e.rms_backward, 0.2 * kCount / kH) << "the plant's counts must actually flicker";
  EXPECT_LT(e.rms_observer, e.rms_backward / 5);
}

TEST(ModelVelocityObserver, NoLagAtConstantAcceleration) {
  // Constant torque → constant q̈ = M⁻¹τ. The backward difference lags by q̈ h/2 (closed form);
  // the observer, told the torque, has no lag: its mean error is below 2 % of that.
  const double tau[2] = {4, -1};
  const double a0 = (tau[0] - 0.5 * tau[1]) / 1.75, a1 = (-0.5 * tau[0] + 2 * tau[1]) / 1.75;
  const double lag = 0.5 * kH * 0.5 * (a0 + a1);  // mean over both joints of q̈ h / 2
  const Errors e = run(20, 2, [&](double, int i) { return tau[i]; });
  EXPECT_NEAR(e.mean_backward, -lag, 0.05 * std::abs(lag)) << "the test plant's backward difference lags by q̈h/2";
  EXPECT_LT(std::abs(e.mean_observer), 0.02 * std::abs(lag));
  EXPECT_LT(e.rms_observer, e.rms_backward / 5);
}

TEST(ModelVelocityObserver, AConstantModelErrorIsLearnedAndCausesNoLag) {
  // The observer believes 0.8 N·m more acted on each joint than did (e.g. unmodelled friction):
  // its disturbance state converges to −M⁻¹[0.8, 0.8] and the velocity has no lag once settled.
  const double err = 0.8;
  const double d0 = -(err - 0.5 * err) / 1.75, d1 = -(-0.5 * err + 2 * err) / 1.75;
  const Errors e = run(20, 3, press, err, 1.0);
  EXPECT_NEAR(e.final_disturbance[0], d0, 0.05 * std::abs(d0));
  EXPECT_NEAR(e.final_disturbance[1], d1, 0.05 * std::abs(d1));
  EXPECT_LT(std::abs(e.mean_observer), 0.05 * kCount / kH);
  EXPECT_LT(e.rms_observer, e.rms_backward / 5);
}

TEST(ModelVelocityObserver, WithoutTheModelItIsTheKinematicObserverAndLagsUnderAChangingTorque) {
  // With no model input it is the CAN master's tracking observer: at the same low bandwidth a
  // 9 Hz torque component makes it lag, and the model input is what removes that error.
  const Errors with_model = run(20, 5, press);
  const Errors kinematic = [&] {
    // the same run with the model acceleration withheld (a null input)
    ModelVelocityObserver obs;
    obs.configure(1, 20);
    double q = 0, qd = 0, m = 0;
    obs.reset(&m, &qd);
    double sq = 0;
    int counted = 0;
    for (int k = 0; k < 5000; ++k) {
      const double a = press(k * kH, 0) / 2;
      q += kH * qd + 0.5 * kH * kH * a;
      qd += kH * a;
      m = std::round(q / kCount) * kCount;
      obs.step(kH, nullptr, &m);
      if (k * kH >= 0.2) {
        sq += (obs.velocity()[0] - qd) * (obs.velocity()[0] - qd);
        ++counted;
      }
    }
    Errors e;
    e.rms_observer = std::sqrt(sq / counted);
    return e;
  }();
  std::printf("rms velocity error at 20 Hz: with the model %.3g rad/s, kinematic %.3g rad/s\n", with_model.rms_observer,
              kinematic.rms_observer);
  EXPECT_LT(with_model.rms_observer, kinematic.rms_observer / 2);
}

}  // namespace
}  // namespace torquelab::supervisor
