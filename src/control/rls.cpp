// Recursive least squares on dT = J dW, every row of J sharing one regressor dW and
// so one 3x3 weighting P (m^-2): the gain k = P dW / (lambda + dW^T P dW) minimises
// sum lambda^(n-i) |dT_i - J dW_i|^2 over the increments seen.
#include "control/estimator.hpp"

namespace keyhole::control {

extern const ParamSpec rls_keys[2] = {
    {"lambda", ParamType::number, "–", 0.0, 1.0, true, {1.0}, "forgetting factor"},
    {"p0", ParamType::number, "m⁻²", 0.0, 1e20, true, {1e10}, "initial weighting P = p0 I"},
};

namespace {
const std::span<const ParamSpec> kParams = rls_keys;

struct Params {
  double lambda, p0;
};
struct State {
  Mat3 P;  // m^-2, the weighting over W directions
};

void make(const ParamValues& v, EstimatorParams& p) {
  p.own.emplace(Params{param_number(v, kParams, "lambda"), param_number(v, kParams, "p0")});
}
void init(const EstimatorParams& p, EstimatorState& s) {
  s.own.emplace(State{p.own.get<Params>().p0 * Mat3::Identity()});
}
bool update(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  const Params& q = p.own.get<Params>();
  return rls_on_residual(q.lambda, q.p0, s.J_hat, s.own.get<State>().P, dW, dT - s.J_hat * dW);
}
}  // namespace

bool rls_on_residual(double lambda, double p0, Mat3& J_hat, Mat3& P_io, const Vec3& dW, const Vec3& r) {
  const Vec3 Pd = P_io * dW;
  const double den = lambda + dW.dot(Pd);
  if (!(den > 0.0)) return false;
  // two divisions in all (1/den and the forgetting's) where the textbook form has 21
  const Vec3 k = Pd * (1.0 / den);
  const Mat3& P0 = P_io;
  // P - k Pd^T: its upper triangle, mirrored, so P stays symmetric to the bit (with
  // lambda < 1 an asymmetric rounding error would grow as lambda^-n)
  double u[3][3];
  for (int b = 0; b < 3; ++b)
    for (int a = 0; a <= b; ++a) u[a][b] = P0(a, b) - k[a] * Pd[b];
  // forgetting inflates P in the directions not excited; bounded by the starting
  // trace it cannot wind up while the arm holds still
  double f = 1.0;
  if (lambda < 1.0) {
    const double trace = u[0][0] + u[1][1] + u[2][2];
    f = trace > 3.0 * p0 * lambda ? 3.0 * p0 / trace : 1.0 / lambda;
  }
  // J and P built and stored as columns, the shape the next update's products load
  // them in (a load that spans two stores cannot be forwarded and stalls)
  Vec3 J[3], P[3];
  for (int b = 0; b < 3; ++b) {
    J[b] = J_hat.col(b) + r * k[b];
    for (int a = 0; a < 3; ++a) P[b][a] = (a <= b ? u[a][b] : u[b][a]) * f;
  }
  Vec3 zero = Vec3::Zero();  // as all_finite, over every column at once
  for (int b = 0; b < 3; ++b) zero += (J[b] - J[b]) + (P[b] - P[b]);
  if (!(zero.sum() == 0.0)) return false;
  for (int b = 0; b < 3; ++b) {
    J_hat.col(b) = J[b];
    P_io.col(b) = P[b];
  }
  return true;
}

extern const EstimatorKind rls_estimator{EstimatorType::rls, "rls", rls_keys, make, init, update};

}  // namespace keyhole::control
