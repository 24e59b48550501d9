// A Kalman filter on x = vec(J) (row-major, J(r, c) at 3 r + c): a random walk
// x+ = x + w, cov(w) = I3 (x) Q (each row of J walks with Q), observed through the
// increment dT = H x + v with H = I3 (x) dW^T, cov(v) = R.
//
// With R = r I3 the rows of J are observed independently with one gain: if
// P = I3 (x) P_w then P H^T = I3 (x) P_w dW, S = (dW^T P_w dW + r) I3, and
// P - P H^T S^-1 H P + I3 (x) Q = I3 (x) (P_w - P_w dW dW^T P_w / s + Q). P starts as
// sigma0^2 I9 = I3 (x) sigma0^2 I3, so it keeps that shape exactly and the update is
// a 3x3 one (the Kronecker identity is exact; only rounding differs from the 9x9
// form). Any other R couples the rows through S^-1: then the full 9x9 covariance.
#include "control/estimator.hpp"

#include <cmath>

#include <Eigen/LU>

namespace keyhole::control {

namespace {
const ParamSpec kParams[] = {
    {"sigma0", ParamType::number, "–", 0.0, 1e3, true, {1.0}, "initial standard deviation of each entry of J"},
    {"Q", ParamType::covariance, "–", 0.0, 0.0, false, {0, 0, 0, 0, 0, 0, 0, 0, 0},
     "covariance of each row of J's random walk, per update"},
    {"R", ParamType::covariance_definite, "m²", 0.0, 0.0, false, {1e-10, 0, 0, 0, 1e-10, 0, 0, 0, 1e-10},
     "covariance of the measured increment's noise"},
};

struct Params {
  double sigma0;
  Mat3 Q, R;
  bool isotropic;  // R = r I3
};
struct State {
  Mat3 P;   // R = r I3: the covariance of each row of J (vec(J)'s is I3 (x) P)
  Mat9 Pk;  // any other R: the covariance of vec(J), row-major (J(r, c) at 3 r + c)
};

void make(const ParamValues& v, EstimatorParams& p) {
  const Mat3 R = param_matrix(v, kParams, "R");
  p.own.emplace(Params{param_number(v, kParams, "sigma0"), param_matrix(v, kParams, "Q"), R, kalman_isotropic(R)});
}
void init(const EstimatorParams& p, EstimatorState& s) {
  const double s0 = p.own.get<Params>().sigma0;
  s.own.emplace(State{Mat3((s0 * s0) * Mat3::Identity()), Mat9((s0 * s0) * Mat9::Identity())});
}

// R = r I3: one 3x3 covariance P_w (in P) shared by the three rows of J
bool kalman_rows(const Params& p, Mat3& J_hat, State& st, const Vec3& dW, const Vec3& dT) {
  const Vec3 Pd = st.P * dW;
  const double den = p.R(0, 0) + dW.dot(Pd);
  const Vec3 k = Pd / den;
  const Vec3 innovation = dT - J_hat * dW;
  const Mat3 J = J_hat + innovation * k.transpose();
  // P_w - k (P_w dW)^T: symmetric (P_w is), so the upper triangle, mirrored
  Mat3 P;
  for (int b = 0; b < 3; ++b)
    for (int a = 0; a <= b; ++a) P(a, b) = P(b, a) = st.P(a, b) - k[a] * Pd[b] + p.Q(a, b);
  // one finite sum stands for every entry being finite (a NaN or inf anywhere spoils it)
  if (!std::isfinite(J.sum() + P.sum())) return false;
  J_hat = J;
  st.P = P;
  return true;
}

// any R: the full covariance of vec(J). H's Kronecker shape keeps the products small
// (P H^T is three 9x3 slices times dW), and P stays symmetric, so only its upper
// triangle is computed.
bool kalman_full(const Params& p, Mat3& J_hat, State& st, const Vec3& dW, const Vec3& dT) {
  using Mat93 = Eigen::Matrix<double, 9, 3>;
  Mat93 PHt;
  for (int r = 0; r < 3; ++r) PHt.col(r).noalias() = st.Pk.middleCols<3>(3 * r) * dW;
  Mat3 S = p.R;
  for (int r = 0; r < 3; ++r) S.row(r).noalias() += dW.transpose() * PHt.middleRows<3>(3 * r);
  const Mat3 S_inv = S.inverse();  // 3x3: cofactors, no heap
  Mat93 K;
  K.noalias() = PHt * S_inv;
  const Vec3 innovation = dT - J_hat * dW;
  Eigen::Matrix<double, 9, 1> dx;
  dx.noalias() = K * innovation;
  Mat3 J = J_hat;
  for (int r = 0; r < 3; ++r) J.row(r) += dx.segment<3>(3 * r).transpose();
  Mat9 P;
  double sum = J.sum();
  for (int b = 0; b < 9; ++b) {
    for (int a = 0; a <= b; ++a) {
      const double v = st.Pk(a, b) - K.row(a).dot(PHt.row(b));
      P(a, b) = v;
      P(b, a) = v;
      sum += v;
    }
  }
  for (int r = 0; r < 3; ++r) P.block<3, 3>(3 * r, 3 * r) += p.Q;
  if (!std::isfinite(sum)) return false;
  J_hat = J;
  st.Pk = P;
  return true;
}

bool update(const EstimatorParams& ep, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  const Params& p = ep.own.get<Params>();
  State& st = s.own.get<State>();
  return p.isotropic ? kalman_rows(p, s.J_hat, st, dW, dT) : kalman_full(p, s.J_hat, st, dW, dT);
}
}  // namespace

bool kalman_isotropic(const Mat3& R) {
  return R(0, 1) == 0.0 && R(0, 2) == 0.0 && R(1, 0) == 0.0 && R(1, 2) == 0.0 && R(2, 0) == 0.0 &&
         R(2, 1) == 0.0 && R(1, 1) == R(0, 0) && R(2, 2) == R(0, 0);
}

Mat9 kalman_covariance(const EstimatorParams& p, const EstimatorState& s) {
  const State& st = s.own.get<State>();
  if (!p.own.get<Params>().isotropic) return st.Pk;
  Mat9 P = Mat9::Zero();
  for (int r = 0; r < 3; ++r) P.block<3, 3>(3 * r, 3 * r) = st.P;
  return P;
}

extern const EstimatorKind kalman_estimator{EstimatorType::kalman, "kalman", kParams, make, init, update};

}  // namespace keyhole::control
