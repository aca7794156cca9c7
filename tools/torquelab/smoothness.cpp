#include "torquelab/smoothness.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace torquelab::cli {

namespace {

constexpr int kN = SmoothnessMeter::kSegment;

struct Tables {
  std::array<double, kN> hann, cos, sin;
  double hann_mean_square = 0;
  Tables() {
    const double pi = std::acos(-1.0);
    for (int n = 0; n < kN; ++n) {
      hann[n] = 0.5 - 0.5 * std::cos(2 * pi * n / kN);  // periodic Hann
      cos[n] = std::cos(2 * pi * n / kN);
      sin[n] = std::sin(2 * pi * n / kN);
      hann_mean_square += hann[n] * hann[n] / kN;
    }
  }
};

const Tables& tables() {
  static const Tables t;
  return t;
}

}  // namespace

void SmoothnessMeter::run_push(Open& o, double t, const std::vector<double>& tau) {
  run_.push_back(tau);
  run_t_.push_back(t);
  if (static_cast<int>(run_.size()) < kN) return;
  const double span = run_t_.back() - run_t_.front();
  const double fs = span > 0 ? (kN - 1) / span : 0;
  if (std::isfinite(fs) && fs > 0) {
    const Tables& tb = tables();
    const size_t nj = tau.size();
    if (o.hf_power.size() != nj) o.hf_power.assign(nj, 0.0);
    const int k0 = static_cast<int>(std::floor(hf_cutoff_ * kN / fs)) + 1;  // the first bin above the cutoff
    std::array<double, kN> y{};
    const double n_mean = 0.5 * (kN - 1);
    double snn = 0;
    for (int n = 0; n < kN; ++n) snn += (n - n_mean) * (n - n_mean);
    for (size_t j = 0; j < nj; ++j) {
      double mean = 0;
      for (int n = 0; n < kN; ++n) mean += run_[n][j] / kN;
      double snx = 0;
      for (int n = 0; n < kN; ++n) snx += (n - n_mean) * (run_[n][j] - mean);
      const double slope = snx / snn;
      for (int n = 0; n < kN; ++n) y[n] = tb.hann[n] * (run_[n][j] - mean - slope * (n - n_mean));
      double sum = 0;
      for (int k = std::max(k0, 1); k <= kN / 2; ++k) {
        double re = 0, im = 0;
        for (int n = 0; n < kN; ++n) {
          const int i = (k * n) % kN;
          re += y[n] * tb.cos[i];
          im -= y[n] * tb.sin[i];
        }
        sum += (k == kN / 2 ? 1.0 : 2.0) * (re * re + im * im);  // one-sided: the mirror bin too
      }
      o.hf_power[j] += sum / (static_cast<double>(kN) * kN * tb.hann_mean_square);
    }
    ++o.p.hf_segments;
  }
  run_.erase(run_.begin(), run_.begin() + kN / 2);
  run_t_.erase(run_t_.begin(), run_t_.begin() + kN / 2);
}

void SmoothnessMeter::on_status(const std::string& phase, double /*t*/, bool blending, int64_t rate_limited_cycles) {
  if (phases_.empty() || phases_.back().p.controller != phase) {
    Open o;
    o.p.controller = phase;
    o.limited_at_start = phases_.empty() ? rate_limited_cycles : phases_.back().limited_last;
    phases_.push_back(std::move(o));
    run_.clear();  // a spectrum segment belongs to one phase
    run_t_.clear();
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
  if (!consecutive || t <= impact_until_) {
    run_.clear();
    run_t_.clear();
  }
  if (!phases_.empty() && t > impact_until_) run_push(phases_.back(), t, tau);
  if (!phases_.empty()) phases_.back().p.t1 = t;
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
    if (p.hf_segments > 0) {
      double worst = 0;
      for (double e : o.hf_power) worst = std::max(worst, e);
      p.hf_rms = std::sqrt(worst / static_cast<double>(p.hf_segments));
    }
    p.cut = o.limited_last >= 0 && o.limited_at_start >= 0 ? o.limited_last - o.limited_at_start : 0;
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace torquelab::cli
