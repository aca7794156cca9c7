// In-process test rig for the supervisor core: a fake state source (rigid-body plant
// integrated from the model's own M, c, g, with joint damping) runs Supervisor::cycle() in
// a thread, lock-step with the plant, and logs every cycle. Tests call the service API
// from the test thread, as torquelab-supervisor's service thread does.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "controllers/supervisor/supervisor.h"

namespace torquelab::test {

inline std::string source_path(const std::string& rel) { return std::string(TORQUELAB_SOURCE_DIR) + "/" + rel; }
inline std::string binary_path(const std::string& rel) { return std::string(TORQUELAB_BINARY_DIR) + "/" + rel; }
inline std::string test_plugin(const std::string& name) {
  return binary_path("tests/supervisor/plugins/lib" + name + ".so");
}

/// One step of the test plant, M q̈ = τ − c − g − b q̇ with the model's own M, c, g, by
/// semi-implicit Euler.
inline void step_plant(Model& plant, ModelData& pd, double damping, const VectorN& tau, VectorN& q, VectorN& qd,
                       double dt = 1e-3) {
  plant.compute(q, qd, pd);
  const VectorN qdd = pd.M_inv * (tau - pd.c - pd.g - damping * qd);
  qd += dt * qdd;
  q += dt * qd;
}

struct CycleLog {
  int64_t cycle = 0;
  double t = 0;
  supervisor::CycleResult result{};
  VectorN tau, q, qd;
  WrenchReading ft;  // what the cycle was given (status kAbsent: none)
};

class Rig {
 public:
  explicit Rig(const std::string& robot_yaml, supervisor::Options opt = {}, double pace_us = 100)
      : robot_(load_robot(source_path(robot_yaml))), sup_(robot_, opt), plant_(robot_), pace_us_(pace_us) {
    n_ = robot_.config.num_joints();
    pd_ = plant_.make_data();
    q_ = Eigen::Map<const Eigen::VectorXd>(robot_.config.home.data(), n_);
    qd_.setZero(n_);
    plant_.compute(q_, qd_, pd_);
    tau_ = pd_.g;  // what a HAL in hold would apply at rest
    tau_meas_ = tau_;
    log_.reserve(120000);
  }
  ~Rig() { stop(); }

  supervisor::Supervisor& sup() { return sup_; }
  const RobotDescription& robot() const { return robot_; }
  int n() const { return n_; }

  void start() {
    running_ = true;
    thread_ = std::thread([this] { loop(); });
    wait_cycles(5);
  }
  void stop() {
    if (!running_) return;
    running_ = false;
    thread_.join();
  }
  int64_t cycles() const { return logged_.load(); }
  /// Frozen: the plant stands still (state constant), so outputs are exact functions of the law.
  void set_frozen(bool f) { frozen_ = f; }
  void wait_cycles(int64_t k) {
    const int64_t target = cycles() + k;
    while (cycles() < target) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  /// From the next cycle on, every cycle gets this F/T reading (sensor frame, as wrench_t).
  void set_ft(const Vector6& wrench, WrenchReading::Status status = WrenchReading::kOk) {
    std::lock_guard<std::mutex> l(ft_mutex_);
    ft_.wrench = wrench;
    ft_.status = status;
  }
  /// Log entries [0, cycles()) are complete and stable.
  const CycleLog& at(int64_t i) const { return log_[i]; }

 private:
  void loop() {
    const double dt = 1e-3, b = robot_.config.sim.joint_damping;
    int64_t utime = 1'000'000, seq = 0;
    while (running_ && log_.size() < log_.capacity()) {
      supervisor::JointStateView v{utime, seq, n_, q_.data(), qd_.data(), tau_meas_.data(), tau_.data()};
      CycleLog e;
      e.cycle = seq;
      e.t = utime * 1e-6;
      {
        std::lock_guard<std::mutex> l(ft_mutex_);
        e.ft = ft_;
      }
      e.ft.seq = seq;
      e.result = sup_.cycle(v, e.ft.status == WrenchReading::kAbsent ? nullptr : &e.ft, false);
      if (e.result == supervisor::CycleResult::kOk) tau_ = sup_.torque();
      e.tau = tau_;
      e.q = q_;
      e.qd = qd_;
      log_.push_back(e);
      logged_.store(static_cast<int64_t>(log_.size()));
      // The plant (step_plant).
      if (frozen_) {
        qd_.setZero();
        utime += 1000;
        ++seq;
        if (pace_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(static_cast<int>(pace_us_)));
        continue;
      }
      step_plant(plant_, pd_, b, tau_, q_, qd_, dt);
      tau_meas_ = tau_;
      utime += 1000;
      ++seq;
      if (pace_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(static_cast<int>(pace_us_)));
    }
  }

  RobotDescription robot_;
  supervisor::Supervisor sup_;
  Model plant_;
  ModelData pd_;
  double pace_us_;
  int n_ = 0;
  VectorN q_, qd_, tau_, tau_meas_;
  std::vector<CycleLog> log_;
  std::mutex ft_mutex_;
  WrenchReading ft_;
  std::atomic<int64_t> logged_{0};
  std::atomic<bool> running_{false}, frozen_{false};
  std::thread thread_;
};

}  // namespace torquelab::test
