// A Kalman filter on x = vec(J) (row-major, J(r, c) at 3 r + c): a random walk
// x+ = x + w, cov(w) = I3 (x) Q (each row of J walks with Q), observed through the
// increment dT = H x + v with H = I3 (x) dW^T, cov(v) = R. H's Kronecker shape keeps
// the products small (P H^T is three 9x3 slices times dW), and P stays symmetric, so
// only its upper triangle is computed.
#include "control/estimator.hpp"

#include <cmath>

#include <Eigen/LU>

namespace keyhole::control {

bool kalman_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  using Mat93 = Eigen::Matrix<double, 9, 3>;
  Mat93 PHt;
  for (int r = 0; r < 3; ++r) PHt.col(r).noalias() = s.Pk.middleCols<3>(3 * r) * dW;
  Mat3 S = p.R;
  for (int r = 0; r < 3; ++r) S.row(r).noalias() += dW.transpose() * PHt.middleRows<3>(3 * r);
  const Mat3 S_inv = S.inverse();  // 3x3: cofactors, no heap
  Mat93 K;
  K.noalias() = PHt * S_inv;
  const Vec3 innovation = dT - s.J_hat * dW;
  Eigen::Matrix<double, 9, 1> dx;
  dx.noalias() = K * innovation;
  Mat3 J = s.J_hat;
  for (int r = 0; r < 3; ++r) J.row(r) += dx.segment<3>(3 * r).transpose();
  // P - K (P H^T)^T = P - P H^T S^-1 H P: symmetric, so the upper triangle, mirrored
  Mat9 P;
  double sum = J.sum();
  for (int b = 0; b < 9; ++b) {
    for (int a = 0; a <= b; ++a) {
      const double v = s.Pk(a, b) - K.row(a).dot(PHt.row(b));
      P(a, b) = v;
      P(b, a) = v;
      sum += v;
    }
  }
  for (int r = 0; r < 3; ++r) P.block<3, 3>(3 * r, 3 * r) += p.Q;
  // one finite sum stands for every entry being finite (a NaN or inf anywhere spoils it)
  if (!std::isfinite(sum)) return false;
  s.J_hat = J;
  s.Pk = P;
  return true;
}

}  // namespace keyhole::control
