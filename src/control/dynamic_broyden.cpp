// Dynamic Broyden (Piepmeier, McMurray & Lipkin, "Uncalibrated dynamic visual
// servoing", IEEE T-RA 20(1), 2004): the RLS form of Broyden with the target-motion
// term taken out of the increment, J += (dT - (dy/dt) dt - J dW) k^T. When T is an
// image error (target - tip), the target's own motion enters dT; a static estimator
// fits it to dW and is biased, this one is not (given the motion term).
#include "control/estimator.hpp"

namespace keyhole::control {

namespace {
// RLS on the regressor phi = (dW, dt) with the parameters [J | drift_rate]: where the
// motion term is not observed (an eye-in-hand image), the target's motion is taken as
// a drift of the error that changes slowly against the forgetting horizon. Its dt
// column tells a move of the target from a move of the arm, once the arm has moved in
// ways the drift alone cannot explain.
bool with_drift(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  using Vec4 = Eigen::Vector4d;
  const double dt = static_cast<double>(s.steps) * p.dt;
  const Vec4 phi(dW[0], dW[1], dW[2], dt);
  const Vec4 Pphi = s.P4 * phi;
  const double den = p.lambda + phi.dot(Pphi);
  if (!(den > 0.0)) return false;
  const double inv_den = 1.0 / den;
  const Vec4 k = Pphi * inv_den;
  const Vec3 r = dT - s.motion - s.J_hat * dW - s.drift_rate * dt;
  const Mat3 J = s.J_hat + r * k.head<3>().transpose();
  const Vec3 drift = s.drift_rate + r * k[3];
  // the upper triangle, mirrored: P stays symmetric to the bit
  Eigen::Matrix4d P;
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a <= b; ++a) P(a, b) = P(b, a) = s.P4(a, b) - k[a] * Pphi[b];
  if (p.lambda < 1.0) {
    // as rls: forgetting bounded by the starting trace, so no wind-up at rest
    const double trace = P.trace();
    P *= trace > 4.0 * p.p0 * p.lambda ? 4.0 * p.p0 / trace : 1.0 / p.lambda;
  }
  if (!all_finite(J) || !all_finite(drift) || !all_finite(P)) return false;
  s.J_hat = J;
  s.drift_rate = drift;
  s.P4 = P;
  return true;
}
}  // namespace

bool dynamic_broyden_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW,
                          const Vec3& dT) {
  if (p.drift) return with_drift(p, s, dW, dT);
  return rls_on_residual(p, s, dW, dT - s.motion - s.J_hat * dW);
}

}  // namespace keyhole::control
