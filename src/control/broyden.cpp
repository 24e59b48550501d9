// Broyden's rank-one secant update (eq. 12): the paper's estimator. It is RLS with
// the gain fixed at alpha dW / |dW|^2 (see README, "Estimators"): it corrects J only
// along the direction it just moved in.
#include "control/estimator.hpp"

namespace keyhole::control {

Mat3 broyden_update(const Mat3& J, const Vec3& dW, const Vec3& dT, double alpha) {
  return J + (alpha / dW.squaredNorm()) * (dT - J * dW) * dW.transpose();
}

bool broyden_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  const Mat3 next = broyden_update(s.J_hat, dW, dT, p.broyden.alpha);
  if (!next.allFinite()) return false;
  s.J_hat = next;
  return true;
}

}  // namespace keyhole::control
