// Dynamic Broyden (Piepmeier, McMurray & Lipkin, "Uncalibrated dynamic visual
// servoing", IEEE T-RA 20(1), 2004): the RLS form of Broyden with the target-motion
// term taken out of the increment, J += (dT - (dy/dt) dt - J dW) k^T. When T is an
// image error (target - tip), the target's own motion enters dT; a static estimator
// fits it to dW and is biased, this one is not (given the motion term).
#include "control/estimator.hpp"

namespace keyhole::control {

namespace {
struct Params {
  double lambda, p0;
};
struct State {
  Mat3 P;                  // m^-2, the weighting over W directions (the motion observed)
  Eigen::Matrix4d P4;      // over the regressor (dW, dt), m^-2 and s^-2 (with drift)
  Vec3 drift_rate;         // m/s, the error's drift rate fitted beside J (with drift)
};

void make(const ParamValues& v, EstimatorParams& p) {
  const std::span<const ParamSpec> keys = rls_keys;
  p.own.emplace(Params{param_number(v, keys, "lambda"), param_number(v, keys, "p0")});
}
void init(const EstimatorParams& p, EstimatorState& s) {
  const double p0 = p.own.get<Params>().p0;
  s.own.emplace(State{Mat3(p0 * Mat3::Identity()), Eigen::Matrix4d(p0 * Eigen::Matrix4d::Identity()), Vec3::Zero()});
}

// RLS on the regressor phi = (dW, dt) with the parameters [J | drift_rate]: where the
// motion term is not observed (an eye-in-hand image), the target's motion is taken as
// a drift of the error that changes slowly against the forgetting horizon. Its dt
// column tells a move of the target from a move of the arm, once the arm has moved in
// ways the drift alone cannot explain.
bool with_drift(const EstimatorParams& ep, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  using Vec4 = Eigen::Vector4d;
  const Params& p = ep.own.get<Params>();
  State& st = s.own.get<State>();
  const double dt = static_cast<double>(s.steps) * ep.dt;
  const Vec4 phi(dW[0], dW[1], dW[2], dt);
  const Vec4 Pphi = st.P4 * phi;
  const double den = p.lambda + phi.dot(Pphi);
  if (!(den > 0.0)) return false;
  const double inv_den = 1.0 / den;
  const Vec4 k = Pphi * inv_den;
  const Vec3 r = dT - s.motion - s.J_hat * dW - st.drift_rate * dt;
  const Mat3 J = s.J_hat + r * k.head<3>().transpose();
  const Vec3 drift = st.drift_rate + r * k[3];
  // the upper triangle, mirrored: P stays symmetric to the bit
  Eigen::Matrix4d P;
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a <= b; ++a) P(a, b) = P(b, a) = st.P4(a, b) - k[a] * Pphi[b];
  if (p.lambda < 1.0) {
    // as rls: forgetting bounded by the starting trace, so no wind-up at rest
    const double trace = P.trace();
    P *= trace > 4.0 * p.p0 * p.lambda ? 4.0 * p.p0 / trace : 1.0 / p.lambda;
  }
  if (!all_finite(J) || !all_finite(drift) || !all_finite(P)) return false;
  s.J_hat = J;
  st.drift_rate = drift;
  st.P4 = P;
  return true;
}

bool update(const EstimatorParams& ep, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  if (ep.drift) return with_drift(ep, s, dW, dT);
  const Params& p = ep.own.get<Params>();
  return rls_on_residual(p.lambda, p.p0, s.J_hat, s.own.get<State>().P, dW, dT - s.motion - s.J_hat * dW);
}
}  // namespace

Vec3 drift_rate(const EstimatorState& s) { return s.own.get<State>().drift_rate; }

extern const EstimatorKind dynamic_broyden_estimator{EstimatorType::dynamic_broyden, "dynamic_broyden", rls_keys, make,
                                                 init, update};

}  // namespace keyhole::control
