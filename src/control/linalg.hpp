// Small fixed-size linear algebra for the controllers: a 3x3 solve that never
// inverts a near-singular matrix blindly. Inline and allocation-free: it sits in the
// 1 kHz control step of every law.
#pragma once

#include <cmath>

#include "core/types.hpp"

namespace keyhole::control {

// Below this Hadamard ratio a matrix is treated as singular: the solve switches to
// damped least squares and scene validation refuses it as a J_hat0.
inline constexpr double kSingularRatio = 1e-3;

namespace detail {
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return Vec3(a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(),
              a.x() * b.y() - a.y() * b.x());
}
inline double det(const Mat3& m) { return m.col(0).dot(cross(m.col(1), m.col(2))); }
// Cramer's rule with the triple products written out: cheaper than LU for 3x3 and
// exact to rounding when well conditioned.
inline Vec3 cofactor_solve(const Mat3& m, const Vec3& b, double d) {
  const Vec3 c0 = m.col(0), c1 = m.col(1), c2 = m.col(2);
  return Vec3(b.dot(cross(c1, c2)), c0.dot(cross(b, c2)), c0.dot(cross(c1, b))) / d;
}
inline double row_product(const Mat3& m) {
  return m.row(0).norm() * m.row(1).norm() * m.row(2).norm();
}
}  // namespace detail

// |det M| / (|r0| |r1| |r2|): 1 for orthogonal rows, 0 for singular, scale-free
// (Hadamard's inequality bounds it by 1). 0 for a matrix with a zero row.
inline double hadamard_ratio(const Mat3& m) {
  const double rows = detail::row_product(m);
  if (!(rows > 0.0) || !std::isfinite(rows)) return 0.0;
  return std::abs(detail::det(m)) / rows;
}

enum class SolveKind { exact, damped };

struct SolveResult {
  Vec3 x;
  SolveKind kind;
};

// x with M x = b. When M is near singular (hadamard_ratio < kSingularRatio) returns
// the damped least-squares solution M^T (M M^T + lambda^2 I)^-1 b instead, with
// lambda = 1e-2 |M|, so the command stays bounded and points the right way.
inline SolveResult guarded_solve(const Mat3& m, const Vec3& b) {
  const double d = detail::det(m);
  const double rows = detail::row_product(m);
  if (rows > 0.0 && std::abs(d) >= kSingularRatio * rows) {
    return {detail::cofactor_solve(m, b, d), SolveKind::exact};
  }
  const double scale = m.norm();
  const double lambda = 1e-2 * (scale > 0.0 ? scale : 1.0);
  const Mat3 a = m * m.transpose() + lambda * lambda * Mat3::Identity();
  const Vec3 y = detail::cofactor_solve(a, b, detail::det(a));
  return {m.transpose() * y, SolveKind::damped};
}

}  // namespace keyhole::control
