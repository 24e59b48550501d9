// Recursive least squares on dT = J dW, every row of J sharing one regressor dW and
// so one 3x3 weighting P (m^-2): the gain k = P dW / (lambda + dW^T P dW) minimises
// sum lambda^(n-i) |dT_i - J dW_i|^2 over the increments seen.
#include "control/estimator.hpp"

namespace keyhole::control {

bool rls_on_residual(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& r) {
  const Vec3 Pd = s.P * dW;
  const double den = p.lambda + dW.dot(Pd);
  if (!(den > 0.0)) return false;
  const Vec3 k = Pd / den;
  const Mat3 J = s.J_hat + r * k.transpose();
  // (Pd Pd^T) / den is symmetric to the bit, so P stays symmetric: with lambda < 1 an
  // asymmetric rounding error would grow as lambda^-n
  Mat3 P = s.P - (Pd * Pd.transpose()) / den;
  // forgetting inflates P in the directions not excited; bounded by the starting
  // trace it cannot wind up while the arm holds still
  if (p.lambda < 1.0) {
    P /= p.lambda;
    const double trace = P.trace(), cap = 3.0 * p.p0;
    if (trace > cap) P *= cap / trace;
  }
  if (!J.allFinite() || !P.allFinite()) return false;
  s.J_hat = J;
  s.P = P;
  return true;
}

bool rls_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  return rls_on_residual(p, s, dW, dT - s.J_hat * dW);
}

}  // namespace keyhole::control
