#include "sim/target.hpp"

#include <algorithm>
#include <cmath>

namespace keyhole::sim {

void TrackingAccumulator::Sums::add(const Vec3& e, const Vec3& v, double tol) {
  const double en = e.norm();
  n += 1;
  within += en <= tol ? 1 : 0;
  sq += en * en;
  max = std::max(max, en);
  ev += e.dot(v);
  vv += v.squaredNorm();
}

void TrackingAccumulator::add(double t, const Vec3& e, const Vec3& v) {
  if (!from_ && e.norm() <= tol_) from_ = t;
  if (from_) converged_.add(e, v, tol_);
  if (t >= half_) second_half_.add(e, v, tol_);
}

TrackingResult TrackingAccumulator::result() const {
  TrackingResult r;
  r.from = from_;
  const Sums& s = from_ ? converged_ : second_half_;
  if (s.n > 0) {
    r.rms_error = std::sqrt(s.sq / s.n);
    r.max_error = s.max;
    r.within_tolerance = s.within / s.n;
  }
  if (s.vv > 0.0) r.mean_lag = s.ev / s.vv;
  return r;
}

}  // namespace keyhole::sim
