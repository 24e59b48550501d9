#include "control/linalg.hpp"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace keyhole::control {

double hadamard_ratio(const Mat3& m) {
  const double rows = m.row(0).norm() * m.row(1).norm() * m.row(2).norm();
  if (!(rows > 0.0) || !std::isfinite(rows)) return 0.0;
  return std::abs(m.determinant()) / rows;
}

namespace {
// Cofactor solve: cheaper than LU for 3x3, exact to rounding when well conditioned.
Vec3 cofactor_solve(const Mat3& m, const Vec3& b, double det) {
  const Vec3 c0 = m.col(0), c1 = m.col(1), c2 = m.col(2);
  // Cramer's rule with the triple products written out.
  return Vec3(b.dot(c1.cross(c2)), c0.dot(b.cross(c2)), c0.dot(c1.cross(b))) / det;
}
}  // namespace

SolveResult guarded_solve(const Mat3& m, const Vec3& b) {
  const double det = m.determinant();
  const double rows = m.row(0).norm() * m.row(1).norm() * m.row(2).norm();
  if (rows > 0.0 && std::abs(det) >= kSingularRatio * rows) {
    return {cofactor_solve(m, b, det), SolveKind::exact};
  }
  // damping: a small fraction of the matrix's own size keeps units consistent
  const double scale = m.norm();
  const double lambda = 1e-2 * (scale > 0.0 ? scale : 1.0);
  const Mat3 a = m * m.transpose() + lambda * lambda * Mat3::Identity();
  const Vec3 y = cofactor_solve(a, b, a.determinant());
  return {m.transpose() * y, SolveKind::damped};
}

}  // namespace keyhole::control
