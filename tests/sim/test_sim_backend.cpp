// SimBackend: the drive state machine, firmware-like limits, brakes and the sensor, seen
// only through the hal::Backend interface the HAL loop uses.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/sim_backend.h"
#include "sim_test_util.h"

namespace torquelab::sim {
namespace {

using hal::DriveState;
using test::robot;

void cycle(hal::Backend& b, const std::vector<double>& tau, int n = 1) {
  for (int k = 0; k < n; ++k) {
    b.read();
    auto drives = b.drives();
    for (size_t i = 0; i < drives.size(); ++i) drives[i]->write_torque(tau[i]);
    b.write();
  }
  b.read();
}

TEST(SimBackend, DescribesItself) {
  SimBackend planar(robot("planar2"));
  EXPECT_EQ(planar.name(), "sim");
  EXPECT_TRUE(planar.hold_by_torque());
  EXPECT_EQ(planar.ft_sensor(), nullptr) << "planar2 has no F/T sensor";
  ASSERT_EQ(planar.drives().size(), 2u);
  EXPECT_EQ(planar.drives()[1]->name(), "joint2");

  SimBackend iiwa(robot("iiwa14"));
  ASSERT_NE(iiwa.ft_sensor(), nullptr);
  EXPECT_EQ(iiwa.ft_sensor()->frame(), "ft_sensor");
  EXPECT_EQ(iiwa.ft_sensor()->read().status, hal::FtStatus::Ok);
  EXPECT_EQ(iiwa.drives().size(), 7u);
}

// The shipped iiwa14 simulates its encoders (robot.yaml sim.encoder_resolution): its drives
// publish positions on the count grid and, as a drive that reports counts does, the difference of
// two consecutive counts over the step for q̇, and the backend says so (hal_status_t.velocity_source).
// The ideal plant publishes its own exact q̇.
TEST(SimBackend, AnEncoderOfCountsGivesTheBackwardDifferenceOfTheCounts) {
  RobotDescription r = test::realistic_robot("iiwa14");
  const double res = r.config.sim.encoder_resolution;
  ASSERT_GT(res, 0) << "the shipped iiwa14 simulates its encoders";
  SimBackend b(r);
  EXPECT_EQ(b.velocity_source(), "backward_difference");
  auto drives = b.drives();
  for (auto* d : drives) d->enable();
  std::vector<double> prev(7);
  int moving = 0;
  for (int k = 0; k < 200; ++k) {
    b.read();
    for (size_t i = 0; i < 7; ++i) {
      const hal::JointSample s = drives[i]->read();
      const double counts = s.position / res;
      EXPECT_NEAR(counts, std::round(counts), 1e-6) << "joint " << i << " step " << k;
      if (k > 0) {
        EXPECT_EQ(s.velocity, (s.position - prev[i]) / 1e-3) << "joint " << i << " step " << k;
        moving += s.velocity != 0;
      }
      prev[i] = s.position;
      drives[i]->write_torque(0.0);  // no torque: the arm falls, the counts change
    }
    b.write();
  }
  EXPECT_GT(moving, 100) << "the arm fell: the differences must not all be zero";

  SimBackend ideal(test::robot("iiwa14"));
  EXPECT_EQ(ideal.velocity_source(), "plant");
  for (auto* d : ideal.drives()) d->enable();
  cycle(ideal, std::vector<double>(7, 0.0), 50);
  double q[7], qd[7];
  ideal.plant().true_joint_state(q, qd);
  for (size_t i = 0; i < 7; ++i) EXPECT_EQ(ideal.drives()[i]->read().velocity, qd[i]) << "joint " << i;
}

TEST(SimBackend, DrivesStartDisabledAndBrakesHoldTheArm) {
  SimBackend b(robot("iiwa14"));
  for (auto* d : b.drives()) EXPECT_EQ(d->state(), DriveState::Disabled);
  b.read();
  std::vector<double> q0;
  for (auto* d : b.drives()) q0.push_back(d->read().position);
  cycle(b, std::vector<double>(7, 30.0), 300);  // torque staged while disabled: not applied
  for (size_t i = 0; i < 7; ++i) {
    EXPECT_EQ(b.drives()[i]->read().position, q0[i]) << "joint " << i;
    EXPECT_EQ(b.drives()[i]->read().torque, 0.0) << "joint " << i;
  }
  // The sensor of a braked, still arm reads the tool weight.
  const auto w = b.ft_sensor()->read();
  EXPECT_NEAR(std::sqrt(w.force[0] * w.force[0] + w.force[1] * w.force[1] + w.force[2] * w.force[2]), 0.5 * 9.81, 1e-6);
}

TEST(SimBackend, EnabledDriveAppliesStagedTorqueWithFirmwareLimits) {
  const RobotDescription r = robot("planar2");  // torque limit 50 N·m, rate 1000 N·m/s
  SimBackend b(r);
  auto drives = b.drives();
  for (auto* d : drives) d->enable();
  for (auto* d : drives) EXPECT_EQ(d->state(), DriveState::Enabled);
  cycle(b, {0.5, -0.25});
  EXPECT_EQ(drives[0]->read().torque, 0.5);
  EXPECT_EQ(drives[1]->read().torque, -0.25);
  double tau[2];
  b.plant().applied_torque(tau);
  EXPECT_EQ(tau[0], 0.5) << "torque_measured is what the plant received";
  // After the pre-loaded first cycle, a step to 1000 N·m: +1 N·m per 1 ms cycle, then
  // saturated at 50.
  cycle(b, {1000.0, -0.25});
  EXPECT_NEAR(drives[0]->read().torque, 1.5, 1e-12);
  cycle(b, {1000.0, -0.25}, 60);
  EXPECT_EQ(drives[0]->read().torque, 50.0);
  // The joint moves once enabled (brake released).
  EXPECT_GT(std::abs(drives[0]->read().velocity), 0.1);
}

TEST(SimBackend, QuickStopBrakesAndEnableResumes) {
  SimBackend b(robot("planar2"));
  auto drives = b.drives();
  for (auto* d : drives) d->enable();
  cycle(b, {0.0, 0.0}, 50);  // falls under gravity
  for (auto* d : drives) d->quick_stop();
  for (auto* d : drives) EXPECT_EQ(d->state(), DriveState::QuickStop);
  cycle(b, {5.0, 5.0});
  const double q0 = drives[0]->read().position;
  cycle(b, {5.0, 5.0}, 100);
  EXPECT_EQ(drives[0]->read().position, q0);
  EXPECT_EQ(drives[0]->read().velocity, 0.0);
  EXPECT_EQ(drives[0]->read().torque, 0.0);
  for (auto* d : drives) d->enable();
  EXPECT_EQ(drives[0]->state(), DriveState::Enabled);
  cycle(b, {0.0, 0.0}, 20);
  EXPECT_NE(drives[0]->read().position, q0);
  for (auto* d : drives) d->disable();
  EXPECT_EQ(drives[0]->state(), DriveState::Disabled);
  drives[0]->quick_stop();
  EXPECT_EQ(drives[0]->state(), DriveState::Disabled) << "quick stop of a disabled drive is a no-op";
}

TEST(SimBackend, NonFiniteTorqueFaultsTheDrive) {
  SimBackend b(robot("planar2"));
  auto drives = b.drives();
  for (auto* d : drives) d->enable();
  cycle(b, {std::nan(""), 0.0});
  EXPECT_EQ(drives[0]->state(), DriveState::Fault);
  EXPECT_EQ(drives[0]->fault_code(), SimBackend::kFaultNonFiniteTorque);
  EXPECT_EQ(drives[1]->state(), DriveState::Enabled);
  EXPECT_EQ(drives[0]->read().torque, 0.0);
  drives[0]->enable();
  EXPECT_EQ(drives[0]->state(), DriveState::Fault) << "enable is refused while faulted";
  drives[0]->disable();
  EXPECT_EQ(drives[0]->state(), DriveState::Disabled);
  EXPECT_EQ(drives[0]->fault_code(), 0);
  EXPECT_TRUE(b.last_error().empty());
}

TEST(SimBackend, GravityCompensationThroughDrivesHoldsTheArm) {
  // The HAL's hold through the backend: τ = g(q) from the model, brakes released.
  const RobotDescription r = robot("iiwa14");
  SimBackend b(r);  // firmware limits on: brake release pre-loads g(q), no sag
  Model model(r);
  ModelData d = model.make_data();
  auto drives = b.drives();
  for (auto* dr : drives) dr->enable();
  b.read();
  VectorN q0(7), q(7), qd(7);
  for (int i = 0; i < 7; ++i) q0[i] = drives[i]->read().position;
  double drift = 0;
  for (int k = 0; k < 1000; ++k) {
    b.read();
    for (int i = 0; i < 7; ++i) {
      q[i] = drives[i]->read().position;
      qd[i] = drives[i]->read().velocity;
    }
    drift = std::max(drift, (q - q0).cwiseAbs().maxCoeff());
    model.compute(q, qd, d);
    for (int i = 0; i < 7; ++i) drives[i]->write_torque(d.g[i]);
    b.write();
  }
  EXPECT_LT(drift, 1e-3);
}

}  // namespace
}  // namespace torquelab::sim
