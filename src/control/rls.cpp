// Recursive least squares on dT = J dW, every row of J sharing one regressor dW and
// so one 3x3 weighting P (m^-2): the gain k = P dW / (lambda + dW^T P dW) minimises
// sum lambda^(n-i) |dT_i - J dW_i|^2 over the increments seen.
#include "control/estimator.hpp"

namespace keyhole::control {

bool rls_on_residual(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& r) {
  const Vec3 Pd = s.P * dW;
  const double den = p.lambda + dW.dot(Pd);
  if (!(den > 0.0)) return false;
  // two divisions in all (1/den and the forgetting's) where the textbook form has 21
  const Vec3 k = Pd * (1.0 / den);
  const Mat3& P0 = s.P;
  // P - k Pd^T: its upper triangle, mirrored, so P stays symmetric to the bit (with
  // lambda < 1 an asymmetric rounding error would grow as lambda^-n)
  double u[3][3];
  for (int b = 0; b < 3; ++b)
    for (int a = 0; a <= b; ++a) u[a][b] = P0(a, b) - k[a] * Pd[b];
  // forgetting inflates P in the directions not excited; bounded by the starting
  // trace it cannot wind up while the arm holds still
  double f = 1.0;
  if (p.lambda < 1.0) {
    const double trace = u[0][0] + u[1][1] + u[2][2];
    f = trace > 3.0 * p.p0 * p.lambda ? 3.0 * p.p0 / trace : 1.0 / p.lambda;
  }
  // J and P built and stored as columns, the shape the next update's products load
  // them in (a load that spans two stores cannot be forwarded and stalls)
  Vec3 J[3], P[3];
  for (int b = 0; b < 3; ++b) {
    J[b] = s.J_hat.col(b) + r * k[b];
    for (int a = 0; a < 3; ++a) P[b][a] = (a <= b ? u[a][b] : u[b][a]) * f;
  }
  Vec3 zero = Vec3::Zero();  // as all_finite, over every column at once
  for (int b = 0; b < 3; ++b) zero += (J[b] - J[b]) + (P[b] - P[b]);
  if (!(zero.sum() == 0.0)) return false;
  for (int b = 0; b < 3; ++b) {
    s.J_hat.col(b) = J[b];
    s.P.col(b) = P[b];
  }
  return true;
}

bool rls_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  return rls_on_residual(p, s, dW, dT - s.J_hat * dW);
}

}  // namespace keyhole::control
