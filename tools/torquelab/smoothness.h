// Torque smoothness of a recorded run, phase by phase (`torquelab summarize`, `torquelab export`).
//
// A cycle's step is the largest joint's change of commanded torque from the previous cycle,
// |Δτ| = max_j |τ_j[k] − τ_j[k−1]| (N·m), taken only between commands that answer consecutive
// joint states (state_seq k−1, k): a command the logger dropped leaves a gap, never a double step.
// Per phase (a span with one active controller, as <P>_SUPERVISOR_STATUS names it; a phase begins
// when the switch to it begins):
//   p99       the 99th percentile of the steps (nearest rank), N·m
//   above     cycles with a step > `threshold` (0.5 N·m), and their share of the phase's cycles
//   limited   cycles whose step is the torque-rate limit's (`rate_step` = limit × period, to
//             1e-6 N·m: the supervisor scales a step that would exceed it down to exactly it), and
//             their share; `cut` is the supervisor's own count for the whole phase (the increase of
//             supervisor_status_t.rate_limited_cycles over it), impact included
//   blend     the largest step while a cross-fade into this phase ran (status blending_to set)
//   impact    steps within `impact_window` (50 ms) after a contact began (contact force rising
//             through `contact_force`, 1 N, after it was below half of it): counted apart,
//             left out of p99, above and limited — the impact of a stiff tool on a stiff
//             surface is a step by nature
// Pure bookkeeping: no I/O, times are the caller's (HAL time, s).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace torquelab::cli {

struct SmoothnessPhase {
  std::string controller;
  double t0 = 0;
  int64_t cycles = 0;         // steps counted (impact windows excluded)
  int64_t above = 0;          // of them, > threshold
  int64_t impact_cycles = 0;  // steps in an impact window (not in cycles)
  int64_t limited = 0;        // of them, at the rate limit
  int64_t cut = 0;            // the supervisor's rate-limited count over the whole phase
  double p99 = 0, max = 0;    // N·m, impact window excluded
  double impact_max = 0;      // N·m, in the impact windows
  double blend_max = -1;      // N·m; < 0: no cross-fade seen in this phase
  double above_share() const { return cycles ? static_cast<double>(above) / cycles : 0.0; }
  double limited_share() const { return cycles ? static_cast<double>(limited) / cycles : 0.0; }
};

class SmoothnessMeter {
 public:
  explicit SmoothnessMeter(double threshold = 0.5, double impact_window = 0.05, double contact_force = 1.0)
      : threshold_(threshold), impact_window_(impact_window), contact_force_(contact_force) {}

  /// A supervisor status: `phase` the controller in charge (or being blended in), `blending`
  /// whether a cross-fade runs, `rate_limited_cycles` the supervisor's counter.
  void on_status(const std::string& phase, double t, bool blending, int64_t rate_limited_cycles);
  /// A joint command answering joint state `state_seq`, at HAL time t.
  void on_command(int64_t state_seq, double t, const std::vector<double>& tau);
  /// The contact force's magnitude the tool applies (N), at HAL time t.
  void on_contact_force(double t, double force);

  /// The largest step the supervisor lets through (N·m per cycle); 0 (unknown): `limited` stays 0.
  void set_rate_step(double rate_step) { rate_step_ = rate_step; }

  std::vector<SmoothnessPhase> phases() const;
  double threshold() const { return threshold_; }

 private:
  struct Open {
    SmoothnessPhase p;
    std::vector<double> steps;
    int64_t limited_at_start = -1, limited_last = -1;
  };
  double threshold_, impact_window_, contact_force_, rate_step_ = 0;
  std::vector<Open> phases_;
  std::vector<double> prev_tau_;
  int64_t prev_seq_ = -1;
  bool blending_ = false, in_contact_ = false;
  double impact_until_ = -1;
};

}  // namespace torquelab::cli
