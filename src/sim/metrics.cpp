#include "sim/metrics.hpp"

#include <algorithm>

namespace keyhole::sim {

MetricsAccumulator::MetricsAccumulator(double tolerance, const Vec3& T0, const Vec3& delta_T)
    : tol_(tolerance), T0_(T0), dT_norm_(delta_T.norm()) {
  u_ = dT_norm_ > 0.0 ? Vec3(delta_T / dT_norm_) : Vec3::Zero();
}

void MetricsAccumulator::add(double t, const Vec3& T, const Vec3& T_d) {
  const double e = (T_d - T).norm();
  any_ = true;
  last_error_ = e;
  peak_ = std::max(peak_, e);
  if (dT_norm_ > 0.0) overshoot_ = std::max(overshoot_, (T - T0_).dot(u_) - dT_norm_);
  if (e <= tol_) {
    if (!inside_) entered_ = t;
    inside_ = true;
  } else {
    inside_ = false;
  }
}

MetricsResult MetricsAccumulator::result() const {
  MetricsResult r;
  r.final_error = last_error_;
  r.peak_error = peak_;
  r.overshoot = overshoot_;
  if (any_ && inside_) r.convergence_time = entered_;
  return r;
}

}  // namespace keyhole::sim
