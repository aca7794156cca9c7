// A test double for hal::Backend: drives that report a settable sample and record the torque
// the loop wrote. No physics (the loop's decisions are what these tests look at).
#pragma once

#include <string>
#include <vector>

#include "hal/devices.h"

namespace torquelab::hal::fakes {

class FakeDrive : public Drive {
 public:
  explicit FakeDrive(std::string name) : name_(std::move(name)) {}
  const std::string& name() const override { return name_; }
  DriveState state() const override { return state_; }
  int32_t fault_code() const override { return 0; }
  void enable() override { state_ = DriveState::Enabled; }
  void disable() override { state_ = DriveState::Disabled; }
  void quick_stop() override { state_ = DriveState::QuickStop; }
  JointSample read() const override { return sample; }
  void write_torque(double t) override { staged = t; }

  JointSample sample;
  double staged = 0, applied = 0;

 private:
  std::string name_;
  DriveState state_ = DriveState::Disabled;
};

class FakeBackend : public Backend {
 public:
  explicit FakeBackend(const std::vector<std::string>& names, bool hold_by_torque = true)
      : hold_by_torque_(hold_by_torque) {
    for (const auto& n : names) own_.emplace_back(n);
  }
  std::string name() const override { return "fake"; }
  std::vector<Drive*> drives() override {
    std::vector<Drive*> d;
    for (auto& x : own_) d.push_back(&x);
    return d;
  }
  ForceTorqueSensor* ft_sensor() override { return nullptr; }
  void read() override { ++reads; }
  void write() override {
    ++writes;
    for (auto& d : own_) d.applied = d.staged;
  }
  bool hold_by_torque() const override { return hold_by_torque_; }
  std::string velocity_source() const override { return "plant"; }

  std::vector<FakeDrive> own_;
  int reads = 0, writes = 0;

 private:
  bool hold_by_torque_;
};

}  // namespace torquelab::hal::fakes
