// A Kalman filter on x = vec(J) (row-major, J(r, c) at 3 r + c): a random walk
// x+ = x + w, cov(w) = I3 (x) Q (each row of J walks with Q), observed through the
// increment dT = H x + v with H = I3 (x) dW^T, cov(v) = R. H's Kronecker shape keeps
// the products small: P H^T is three 9x3 slices times dW.
#include "control/estimator.hpp"

#include <Eigen/LU>

namespace keyhole::control {

bool kalman_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  using Mat93 = Eigen::Matrix<double, 9, 3>;
  Mat93 PHt;
  for (int r = 0; r < 3; ++r) PHt.col(r) = s.Pk.middleCols<3>(3 * r) * dW;
  Mat3 S = p.R;
  for (int r = 0; r < 3; ++r) S.row(r) += dW.transpose() * PHt.middleRows<3>(3 * r);
  const Mat3 S_inv = S.inverse();  // 3x3: cofactors, no heap
  const Mat93 K = PHt * S_inv;
  const Vec3 innovation = dT - s.J_hat * dW;
  const Eigen::Matrix<double, 9, 1> dx = K * innovation;
  Mat3 J = s.J_hat;
  for (int r = 0; r < 3; ++r) J.row(r) += dx.segment<3>(3 * r).transpose();
  Mat9 P = s.Pk - K * PHt.transpose();
  for (int r = 0; r < 3; ++r) P.block<3, 3>(3 * r, 3 * r) += p.Q;
  if (!J.allFinite() || !P.allFinite()) return false;
  s.J_hat = J;
  s.Pk = P;
  return true;
}

}  // namespace keyhole::control
