// The Jacobian estimators of the adaptive law: one family, one file each (broyden.cpp,
// rls.cpp, kalman.cpp, dynamic_broyden.cpp; `fixed`, the gate that never opens, in
// estimator.cpp with the gate itself). Each estimates J in
// dT = J dW from measured increments; all share the increment rule of eq. 14 (an
// update only when |dW| > r_eps, consecutive or accumulated increments). Plain,
// fixed-size and allocation-free, like the controllers. How they relate: see
// docs/estimators-sensors-targets.md.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "control/linalg.hpp"
#include "scene/scene.hpp"

namespace keyhole::control {

using Mat9 = Eigen::Matrix<double, 9, 9>;

// eq. 12's gain and eq. 14's gate; the gate applies to every estimator but fixed
struct BroydenParams {
  double alpha = 0.5;     // eq. 12 gain
  double r_eps = 1e-4;    // m, eq. 14 threshold on |dW|
  Increment increment = Increment::consecutive;
};

struct EstimatorParams {
  EstimatorType type = EstimatorType::broyden;
  BroydenParams broyden;
  double lambda = 1.0;                 // rls, dynamic_broyden: forgetting factor, (0, 1]
  double p0 = 1e10;                    // m^-2, rls, dynamic_broyden: P at the start = p0 I
  double sigma0 = 1.0;                 // kalman: initial sd of each entry of J
  Mat3 Q = Mat3::Zero();               // kalman: per-update covariance of each row of J
  Mat3 R = 1e-10 * Mat3::Identity();   // m^2, kalman: covariance of the increment's noise
  // dynamic_broyden: the target-motion term is not observed (an image error in the
  // probe's frame): it is estimated with J as a drift rate of the error, m/s
  bool drift = false;
  double dt = 1e-3;                    // s, the control period (the drift's regressor)
};

EstimatorParams make_estimator(const BroydenConfig& b, const EstimatorConfig& e);

// Explicit estimator state. `W_ref`, `T_ref` are the previous control iteration
// (consecutive) or the point of the last accepted update (accumulated).
struct EstimatorState {
  Mat3 J_hat = Mat3::Identity();
  Vec3 W_ref = Vec3::Zero();
  Vec3 T_ref = Vec3::Zero();
  bool primed = false;
  std::int64_t updates = 0;
  // rls, dynamic_broyden: weighting over W directions, m^-2; kalman with R = r I: the
  // covariance of each row of J (vec(J)'s is I3 (x) P, see kalman.cpp)
  Mat3 P = Mat3::Zero();
  Mat9 Pk = Mat9::Zero();    // kalman, any other R: covariance of vec(J), row-major (J(r, c) at 3 r + c)
  Vec3 motion = Vec3::Zero();  // dynamic_broyden: target-motion term since W_ref, m
  std::int64_t steps = 0;      // control iterations since W_ref
  // dynamic_broyden with drift: the error's drift rate (m/s) estimated beside J, and
  // the weighting over the regressor (dW, dt), m^-2 and s^-2
  Vec3 drift_rate = Vec3::Zero();
  Eigen::Matrix4d P4 = Eigen::Matrix4d::Zero();
};

// The state an estimator starts from, with J_hat0 as its estimate.
EstimatorState init_estimator(const EstimatorParams& p, const Mat3& J_hat0);

enum class EstimateResult { primed, updated, below_threshold, rejected };

// Every entry finite, with one comparison: x - x is 0 for a finite x and NaN for an
// infinite or NaN one, and a sum of zeros is exactly 0.
template <int R, int C>
inline bool all_finite(const Eigen::Matrix<double, R, C>& m) {
  return (m - m).sum() == 0.0;
}

// ---- the updates, one per file. Each takes the increment (dW, dT) that passed the
// gate and returns false, leaving the state as it was, when the result is not finite.

// broyden.cpp, eq. 12: J + alpha (dT - J dW) dW^T / |dW|^2. Caller guarantees |dW| > 0.
Mat3 broyden_update(const Mat3& J, const Vec3& dW, const Vec3& dT, double alpha);
bool broyden_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT);

// rls.cpp: recursive least squares with forgetting lambda; P never grows past its
// starting trace, so unexcited directions do not wind up.
bool rls_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT);
// the same update on a given residual r (rls: r = dT - J_hat dW)
bool rls_on_residual(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& r);

// kalman.cpp: vec(J) a random walk (process noise Q per row), dT = J dW + v, v ~ N(0, R).
bool kalman_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT);
// R = r I3: the rows of J decouple and the filter keeps one 3x3 covariance (s.P)
bool kalman_isotropic(const Mat3& R);
// the covariance of vec(J) (row-major), whichever form the filter keeps it in
Mat9 kalman_covariance(const EstimatorParams& p, const EstimatorState& s);

// dynamic_broyden.cpp: rls on dT - motion, the part of dT not due to dW (Piepmeier,
// McMurray & Lipkin 2004, the target-motion term of dynamic Broyden). With p.drift the
// motion term is unknown and is fitted too: rls on dT = J dW + drift_rate dt.
bool dynamic_broyden_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW,
                          const Vec3& dT);

// One estimator iteration with the measurements W, T (m). `motion` is the change of T
// since the last call that W did not cause (the target's motion in an image error;
// zero for a tracked tip): only dynamic_broyden uses it. fixed keeps J_hat.
EstimateResult estimate(const EstimatorParams& p, EstimatorState& s, const Vec3& W, const Vec3& T,
                        const Vec3& motion = Vec3::Zero());

// broyden alone (eqs. 12-14), as the paper writes it.
EstimateResult estimate(const BroydenParams& p, EstimatorState& s, const Vec3& W, const Vec3& T);

}  // namespace keyhole::control
