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
//   hf_rms    the torque's RMS above `hf_cutoff` (100 Hz), N·m, of the joint with the most:
//             Welch's method over the phase's runs of consecutive commands (impact windows cut a
//             run), segments of 256 commands with half overlap, each with its least-squares line
//             removed and a Hann window, the one-sided spectrum summed over the bins above the
//             cutoff (Parseval: A·cos at 200 Hz gives A/√2; τ alternating ±a every cycle gives a).
//             The sample rate is the run's own (HAL time); < 0 when no run held 256 commands.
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
  double t1 = 0;              // the last command's time
  double hf_rms = -1;         // N·m; < 0: too short (no 256 consecutive commands)
  int64_t hf_segments = 0;    // Welch segments behind hf_rms
  double above_share() const { return cycles ? static_cast<double>(above) / cycles : 0.0; }
  double limited_share() const { return cycles ? static_cast<double>(limited) / cycles : 0.0; }
};

class SmoothnessMeter {
 public:
  static constexpr int kSegment = 256;  // commands per Welch segment (0.256 s at 1 kHz)

  explicit SmoothnessMeter(double threshold = 0.5, double impact_window = 0.05, double contact_force = 1.0,
                           double hf_cutoff = 100.0)
      : threshold_(threshold), impact_window_(impact_window), contact_force_(contact_force), hf_cutoff_(hf_cutoff) {}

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
    std::vector<double> hf_power;  // per joint: the sum of the segments' power above the cutoff, (N·m)²
  };
  /// Appends a command to the current run; every kSegment/2 commands once it holds kSegment,
  /// adds that segment's power above the cutoff to the phase.
  void run_push(Open& o, double t, const std::vector<double>& tau);
  double threshold_, impact_window_, contact_force_, hf_cutoff_, rate_step_ = 0;
  std::vector<std::vector<double>> run_;  // consecutive commands of the open phase, outside impacts
  std::vector<double> run_t_;
  std::vector<Open> phases_;
  std::vector<double> prev_tau_;
  int64_t prev_seq_ = -1;
  bool blending_ = false, in_contact_ = false;
  double impact_until_ = -1;
};

}  // namespace torquelab::cli
