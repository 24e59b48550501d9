#include "sim/metrics.hpp"

#include <algorithm>

namespace keyhole::sim {

MetricsAccumulator::MetricsAccumulator(double tolerance, const Vec3& T0, const Vec3& delta_T)
    : T0_(T0), dT_norm_(delta_T.norm()) {
  u_ = dT_norm_ > 0.0 ? Vec3(delta_T / dT_norm_) : Vec3::Zero();
  thresholds_[0] = tolerance;
  for (std::size_t i = 0; i < kConvergenceThresholds.size(); ++i)
    thresholds_[i + 1] = kConvergenceThresholds[i];
}

void MetricsAccumulator::add(double t, const Vec3& T, const Vec3& T_d) {
  const double e = (T_d - T).norm();
  any_ = true;
  last_error_ = e;
  peak_ = std::max(peak_, e);
  if (dT_norm_ > 0.0) overshoot_ = std::max(overshoot_, (T - T0_).dot(u_) - dT_norm_);
  for (std::size_t i = 0; i < thresholds_.size(); ++i) {
    if (e <= thresholds_[i]) {
      if (!inside_[i]) entered_[i] = t;
      inside_[i] = true;
    } else {
      inside_[i] = false;
    }
  }
}

MetricsResult MetricsAccumulator::result() const {
  MetricsResult r;
  r.final_error = last_error_;
  r.peak_error = peak_;
  r.overshoot = overshoot_;
  if (any_ && inside_[0]) r.convergence_time = entered_[0];
  for (std::size_t i = 0; i < kConvergenceThresholds.size(); ++i)
    if (any_ && inside_[i + 1]) r.convergence_at[i] = entered_[i + 1];
  return r;
}

}  // namespace keyhole::sim
