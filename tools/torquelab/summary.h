// The figures of a recorded run, phase by phase: what `torquelab summarize` prints, as data, so
// `torquelab experiment` can write them (RUN.summary.json) and `torquelab sweep` can tabulate them.
// A phase is a span with one active controller (from <P>_SUPERVISOR_STATUS; it begins when the
// switch to it begins). Times are HAL time (s), positions base frame (m), torques N·m, forces N.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "robots/description/robot.h"
#include "torquelab/smoothness.h"

namespace torquelab::cli {

struct PhaseFigures {
  std::string controller;
  double t0 = 0, t1 = 0;   // s, HAL time
  double travel = 0;       // m, tip path length
  double max_step = 0;     // N·m, largest per-cycle |Δτ| of the commands (any joint)
  double switch_step = 0;  // N·m, the same in the 50 ms after the phase began
  bool has_goal = false;   // a pose goal was given during the phase
  Eigen::Vector3d goal = Eigen::Vector3d::Zero(), tip_end = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_axes = Eigen::Vector3d::Ones();  // position axes the goal names (1) or leaves free (0)
  double goal_error() const { return (goal - tip_end).cwiseProduct(goal_axes).norm(); }  // m, at the phase's end
  // Contact force along base z the tool applies to the environment (negative: pressing down).
  double force_sum = 0, force_min = 1e9, force_max = -1e9;
  int force_n = 0;              // F/T readings pressing harder than 1 N (the in-contact mean's count)
  bool has_force_goal = false;  // a wrench goal with z force-controlled was given during the phase
  double force_goal = 0;        // N, its z component (the same sign convention)
  double force_mean() const { return force_n ? force_sum / force_n : 0.0; }
};

struct RunSummary {
  struct Sample {
    double t;                  // s, HAL time
    Eigen::Vector3d tip;       // m, base frame
    Eigen::Matrix3d R_sensor;  // base ← sensor
    std::vector<double> tau;   // N·m, HAL applied torque
  };
  std::string file, robot_name, prefix;
  bool has_sensor = false;
  size_t commands = 0;
  int64_t malformed = 0;
  int64_t states_lost = 0;  // joint states missing from the recording (gaps in their seq)
  double rate_step = 0;     // N·m per cycle, the supervisor's torque-rate limit × the period
  std::vector<PhaseFigures> phases;
  std::vector<SmoothnessPhase> smoothness;
  std::vector<Sample> samples;                                          // every joint state
  std::vector<std::pair<double, std::vector<double>>> command_torques;  // every command: t (its state's), τ
  std::vector<std::pair<double, double>> contact;                       // t, fz (N)
  double duration() const { return samples.empty() ? 0.0 : samples.back().t - samples.front().t; }
};

/// Reads the recording `file` of `robot` on channel prefix `prefix`. Throws UsageError when the
/// file cannot be read or holds no joint state.
RunSummary summarize_recording(const std::string& file, const RobotDescription& robot, const std::string& prefix);

/// The figures as JSON: {"file", "duration_s", "states", "commands", "states_lost", "phases": [{"controller", "start_s",
/// "duration_s", "travel_m", "goal_error_mm" (null without a goal), "max_dtau_Nm", "switch_dtau_Nm",
/// "fz_mean_N", "fz_min_N", "fz_max_N", "force_error_N" (nulls without contact or force goal),
/// "p99_dtau_Nm", "above_share", "max_smooth_dtau_Nm", "rate_limited_share", "sup_cut", "blend_max_Nm",
/// "impact_cycles", "impact_max_Nm", "hf_rms_Nm"}]}. Phases and smoothness phases are the same spans, in order.
nlohmann::ordered_json summary_json(const RunSummary& s);

}  // namespace torquelab::cli
