// A target through waypoints: offsets at times, held before the first and after the
// last, linear or a Catmull-Rom spline between them.
#include <algorithm>
#include <cmath>

#include "core/own.hpp"
#include "target/kinds.hpp"

namespace keyhole::target::detail {

namespace {

constexpr const char* kInterpolation[] = {"linear", "cubic"};

constexpr ParamSpec kKeys[] = {
    {.key = "times", .type = ParamType::number_list, .unit = "s", .lo = 0, .hi = 1e6, .lo_open = false, .def = {},
     .doc = "the waypoints' times (held before the first and after the last)", .increasing = true, .required = true},
    {.key = "points", .type = ParamType::vec3_list, .unit = "m", .lo = -0.2, .hi = 0.2, .lo_open = false, .def = {},
     .doc = "the offsets at those times", .note = "one per time", .required = true},
    {.key = "interpolation", .type = ParamType::choice, .unit = "–", .lo = 0, .hi = 1, .lo_open = false, .def = {0},
     .doc = "between waypoints: straight, or Catmull–Rom", .choices = kInterpolation, .choice_count = 2},
};

struct Path {
  std::vector<double> times;  // s, increasing
  std::vector<Vec3> points;   // m
  bool cubic = false;
};

// the path's segment [i, i + 1] holding t, with t inside the times
std::size_t segment(const std::vector<double>& times, double t) {
  const auto it = std::upper_bound(times.begin(), times.end(), t);
  return static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - times.begin() - 1));
}

// Catmull-Rom tangent at point i (one-sided at the ends), m/s
Vec3 tangent(const Path& c, std::size_t i) {
  const std::size_t n = c.times.size();
  const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 >= n ? n - 1 : i + 1;
  return (c.points[b] - c.points[a]) / (c.times[b] - c.times[a]);
}

// position (0) or velocity (1) on the path at t
Vec3 on_path(const Path& c, double t, int derivative) {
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

class PathKind final : public Kind {
 public:
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "offsets through waypoints"; }
  void check(const Scene&, const TargetConfig& g, const std::string& at, std::vector<KeyProblem>& out) const override {
    const std::size_t t = list(g, "times").size(), p = points(g, "points").size();
    if (t == 0 || p == 0) {
      out.push_back({{at}, "a path target needs 'times' and 'points'", {}});
    } else if (t != p) {
      out.push_back({{at + ".points", at},
                     "expected one point per time: " + std::to_string(t) + (t == 1 ? " item" : " items") +
                         " in times, " + std::to_string(p) + (p == 1 ? " item" : " items") + " in points",
                     at + ".points"});
    }
  }
  std::any build(const TargetConfig& g) const override {
    return Path{list(g, "times"), points(g, "points"), number(g, "interpolation") == 1};
  }
  Vec3 offset(const std::any& m, double t) const override { return on_path(own_as<Path>(m), t, 0); }
  Vec3 velocity(const std::any& m, double t) const override { return on_path(own_as<Path>(m), t, 1); }
};

}  // namespace

const Kind& path_kind() {
  static const PathKind kind;
  return kind;
}

}  // namespace keyhole::target::detail
