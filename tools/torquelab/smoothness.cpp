#include "torquelab/smoothness.h"

#include <algorithm>
#include <cmath>

namespace torquelab::cli {

void SmoothnessMeter::on_status(const std::string& phase, double /*t*/, bool blending, int64_t rate_limited_cycles) {
  if (phases_.empty() || phases_.back().p.controller != phase) {
    Open o;
    o.p.controller = phase;
    o.limited_at_start = phases_.empty() ? rate_limited_cycles : phases_.back().limited_last;
    phases_.push_back(std::move(o));
  }
  phases_.back().limited_last = rate_limited_cycles;
  blending_ = blending;
}

void SmoothnessMeter::on_contact_force(double t, double force) {
  // Hysteresis: a contact begins above contact_force and ends below half of it, so a force
  // that chatters around the threshold is one contact, not many impacts.
  if (!in_contact_ && force > contact_force_) {
    in_contact_ = true;
    impact_until_ = t + impact_window_;
  } else if (in_contact_ && force < 0.5 * contact_force_) {
    in_contact_ = false;
  }
}

void SmoothnessMeter::on_command(int64_t state_seq, double t, const std::vector<double>& tau) {
  const bool consecutive = prev_seq_ >= 0 && state_seq == prev_seq_ + 1 && prev_tau_.size() == tau.size();
  if (consecutive && !phases_.empty()) {
    double step = 0;
    for (size_t j = 0; j < tau.size(); ++j) step = std::max(step, std::abs(tau[j] - prev_tau_[j]));
    Open& o = phases_.back();
    if (o.p.cycles == 0 && o.p.impact_cycles == 0) o.p.t0 = t;
    if (blending_) o.p.blend_max = std::max(o.p.blend_max, step);
    if (t <= impact_until_) {
      ++o.p.impact_cycles;
      o.p.impact_max = std::max(o.p.impact_max, step);
    } else {
      o.steps.push_back(step);
      ++o.p.cycles;
      if (step > threshold_) ++o.p.above;
      o.p.max = std::max(o.p.max, step);
    }
  }
  prev_seq_ = state_seq;
  prev_tau_ = tau;
}

std::vector<SmoothnessPhase> SmoothnessMeter::phases() const {
  std::vector<SmoothnessPhase> out;
  for (const Open& o : phases_) {
    SmoothnessPhase p = o.p;
    if (!o.steps.empty()) {
      std::vector<double> s = o.steps;
      // Nearest rank: the smallest step with at least 99 % of the steps at or below it.
      const size_t k = static_cast<size_t>(std::ceil(0.99 * static_cast<double>(s.size()))) - 1;
      std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(k), s.end());
      p.p99 = s[k];
      if (rate_step_ > 0)
        p.limited = std::count_if(o.steps.begin(), o.steps.end(), [&](double x) { return x >= rate_step_ - 1e-6; });
    }
    p.cut = o.limited_last >= 0 && o.limited_at_start >= 0 ? o.limited_last - o.limited_at_start : 0;
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace torquelab::cli
