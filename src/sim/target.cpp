#include "sim/target.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace keyhole::sim {

namespace {
// the path's segment [i, i + 1] holding t, with t inside the times
std::size_t segment(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  return static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - times.begin() - 1));
}

// Catmull-Rom tangent at point i (one-sided at the ends), m/s
Vec3 tangent(const TargetConfig& c, std::size_t i) {
  const std::size_t n = c.times.size();
  const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 >= n ? n - 1 : i + 1;
  return (c.points[b] - c.points[a]) / (c.times[b] - c.times[a]);
}

// position (0) or velocity (1) on the path at t
Vec3 on_path(const TargetConfig& c, double t, int derivative) {
  const std::size_t n = c.times.size();
  if (n == 1 || t <= c.times.front()) return derivative ? Vec3::Zero() : c.points.front();
  if (t >= c.times.back()) return derivative ? Vec3::Zero() : c.points.back();
  const std::size_t i = segment(c.times, t);
  const double h = c.times[i + 1] - c.times[i];
  const double s = (t - c.times[i]) / h;
  const Vec3& p0 = c.points[i];
  const Vec3& p1 = c.points[i + 1];
  if (!c.cubic) return derivative ? Vec3((p1 - p0) / h) : Vec3(p0 + s * (p1 - p0));
  // cubic Hermite with Catmull-Rom tangents: C1 through every point
  const Vec3 m0 = h * tangent(c, i), m1 = h * tangent(c, i + 1);
  if (derivative) {
    const double d00 = 6 * s * s - 6 * s, d10 = 3 * s * s - 4 * s + 1, d01 = -d00, d11 = 3 * s * s - 2 * s;
    return (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h;
  }
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1;
}
}  // namespace

Vec3 TargetMotion::offset(double t) const {
  switch (c_.type) {
    case TargetType::static_target: return Vec3::Zero();
    case TargetType::path: return on_path(c_, t, 0);
    case TargetType::sine:
      return c_.amplitude * std::sin(2.0 * std::numbers::pi * c_.frequency_hz * t + c_.phase_rad);
    case TargetType::tissue: return Vec3::Zero();  // the trial reads the tissue (TissuePoint)
  }
  return Vec3::Zero();
}

Vec3 TargetMotion::velocity(double t) const {
  switch (c_.type) {
    case TargetType::static_target: return Vec3::Zero();
    case TargetType::path: return on_path(c_, t, 1);
    case TargetType::sine: {
      const double w = 2.0 * std::numbers::pi * c_.frequency_hz;
      return c_.amplitude * (w * std::cos(w * t + c_.phase_rad));
    }
    case TargetType::tissue: return Vec3::Zero();
  }
  return Vec3::Zero();
}

TissuePoint::TissuePoint(std::span<const Vec3> x, const Vec3& p, int k) {
  // the k nearest nodes, by a partial selection (k is small), ties to the lower index
  n_ = std::clamp(k, 0, std::min<int>(kMaxNodes, static_cast<int>(x.size())));
  std::array<double, kMaxNodes> d{};
  for (int i = 0; i < n_; ++i) d[static_cast<std::size_t>(i)] = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < x.size(); ++j) {
    const double dj = (x[j] - p).norm();
    int at = n_;
    while (at > 0 && dj < d[static_cast<std::size_t>(at - 1)]) --at;
    if (at == n_) continue;
    for (int i = n_ - 1; i > at; --i) {
      d[static_cast<std::size_t>(i)] = d[static_cast<std::size_t>(i - 1)];
      index_[static_cast<std::size_t>(i)] = index_[static_cast<std::size_t>(i - 1)];
    }
    d[static_cast<std::size_t>(at)] = dj;
    index_[static_cast<std::size_t>(at)] = static_cast<int>(j);
  }
  // inverse-distance weights (Shepard's): a point on a node follows that node alone
  double sum = 0.0;
  for (int i = 0; i < n_; ++i) {
    const auto u = static_cast<std::size_t>(i);
    x0_[u] = x[static_cast<std::size_t>(index_[u])];
    weight_[u] = d[0] < 1e-12 ? (i == 0 ? 1.0 : 0.0) : 1.0 / d[u];
    sum += weight_[u];
  }
  for (int i = 0; i < n_; ++i) weight_[static_cast<std::size_t>(i)] /= sum;
}

Vec3 TissuePoint::displacement(std::span<const Vec3> x) const {
  Vec3 u = Vec3::Zero();
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    u += weight_[k] * (x[static_cast<std::size_t>(index_[k])] - x0_[k]);
  }
  return u;
}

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
