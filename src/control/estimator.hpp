// The Jacobian estimators of the adaptive law: one family, one file each (fixed.cpp,
// broyden.cpp, rls.cpp, kalman.cpp, dynamic_broyden.cpp), listed in estimators.def.
// Each estimates J in dT = J dW from measured increments; all share the increment
// rule of eq. 14 (an update only when |dW| > r_eps, consecutive or accumulated
// increments), which lives here with the table (estimator.cpp). Each kind's file
// declares its keys (core/schema.hpp), its own parameters and state (kept in the
// boxes below, so no other file knows them) and its update. Plain, fixed-size and
// allocation-free, like the controllers. How they relate: see
// docs/estimators-sensors-targets.md.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <span>
#include <utility>

#include <Eigen/Core>

#include "control/linalg.hpp"
#include "core/kind_box.hpp"
#include "core/schema.hpp"
#include "scene/scene.hpp"

namespace keyhole::control {

using Mat9 = Eigen::Matrix<double, 9, 9>;

// eq. 12's gain and eq. 14's gate; the gate applies to every estimator but fixed
struct BroydenParams {
  double alpha = 0.5;     // eq. 12 gain
  double r_eps = 1e-4;    // m, eq. 14 threshold on |dW|
  Increment increment = Increment::consecutive;
};

// the largest kind's parameters (kalman: sigma0, Q, R) and state (kalman: its 9x9
// covariance)
inline constexpr std::size_t kEstimatorParamBytes = 192;
inline constexpr std::size_t kEstimatorStateBytes = 768;

struct EstimatorParams {
  EstimatorType type = EstimatorType::broyden;
  BroydenParams broyden;
  // What the trial tells every estimator (dynamic_broyden reads them): the target's
  // motion is not observed (an image error in the probe's frame) and must be fitted
  // beside J as a drift rate of the error, and the control period (the drift's
  // regressor), s.
  bool drift = false;
  double dt = 1e-3;
  KindBox<kEstimatorParamBytes> own;  // the kind's parameters, as its file declares them
};

// Explicit estimator state. `W_ref`, `T_ref` are the previous control iteration
// (consecutive) or the point of the last accepted update (accumulated).
struct EstimatorState {
  Mat3 J_hat = Mat3::Identity();
  Vec3 W_ref = Vec3::Zero();
  Vec3 T_ref = Vec3::Zero();
  bool primed = false;
  std::int64_t updates = 0;
  Vec3 motion = Vec3::Zero();  // the target-motion term since W_ref, m (the gate sums it)
  std::int64_t steps = 0;      // control iterations since W_ref
  KindBox<kEstimatorStateBytes> own;  // the kind's state: a weighting, a covariance
};

// One estimator kind: the table's row that its own file fills.
struct EstimatorKind {
  EstimatorType type;
  const char* name;                   // controller.estimator.type
  std::span<const ParamSpec> params;  // its keys under controller.estimator
  // its parameters from the values in its keys' slots, into p.own
  void (*make)(const ParamValues& v, EstimatorParams& p);
  // its starting state (J_hat is set already), into s.own
  void (*init)(const EstimatorParams& p, EstimatorState& s);
  // one update with an increment (dW, dT) that passed the gate: false, leaving the
  // state as it was, when the result is not finite. nullptr: it never updates (fixed)
  bool (*update)(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT);
};

// every kind, in estimators.def's order (the index is the EstimatorType)
std::span<const EstimatorKind* const> estimator_kinds();
const EstimatorKind& estimator_kind(EstimatorType t);

EstimatorParams make_estimator(const BroydenConfig& b, const EstimatorConfig& e);
// The values the estimator reads: the config's, or its kind's defaults where they
// were written for another kind's keys (a type changed in code)
ParamValues estimator_values(const EstimatorConfig& e);
// The scene's estimator `type` with its defaults (what a parser or a console starts from).
EstimatorConfig estimator_config(EstimatorType type);
// An estimator's parameters from its defaults and the keys given (tests, tools):
// std::invalid_argument for a key that the kind does not have.
EstimatorParams estimator_params(EstimatorType type, std::initializer_list<std::pair<const char*, double>> numbers = {},
                                 std::initializer_list<std::pair<const char*, Mat3>> matrices = {},
                                 const BroydenParams& gate = {});

// The state an estimator starts from, with J_hat0 as its estimate.
EstimatorState init_estimator(const EstimatorParams& p, const Mat3& J_hat0);

enum class EstimateResult { primed, updated, below_threshold, rejected };

// Every entry finite, with one comparison: x - x is 0 for a finite x and NaN for an
// infinite or NaN one, and a sum of zeros is exactly 0.
template <int R, int C>
inline bool all_finite(const Eigen::Matrix<double, R, C>& m) {
  return (m - m).sum() == 0.0;
}

// ---- shared by kinds

// broyden.cpp, eq. 12: J + alpha (dT - J dW) dW^T / |dW|^2. Caller guarantees |dW| > 0.
Mat3 broyden_update(const Mat3& J, const Vec3& dW, const Vec3& dT, double alpha);
// rls.cpp: one recursive least-squares update of J and its weighting P on a residual r
// (rls: r = dT - J dW), forgetting lambda, P bounded by its starting trace 3 p0.
bool rls_on_residual(double lambda, double p0, Mat3& J, Mat3& P, const Vec3& dW, const Vec3& r);
// rls.cpp: the keys of a forgetting weighting (lambda, p0), rls's and dynamic_broyden's
extern const ParamSpec rls_keys[2];

// ---- what kinds show of their state (tests, tools)

// kalman.cpp: R = r I3, the rows of J decouple and the filter keeps one 3x3 covariance
bool kalman_isotropic(const Mat3& R);
// the covariance of vec(J) (row-major), whichever form the filter keeps it in
Mat9 kalman_covariance(const EstimatorParams& p, const EstimatorState& s);
// dynamic_broyden.cpp: the error's drift rate fitted beside J (p.drift), m/s
Vec3 drift_rate(const EstimatorState& s);

// One estimator iteration with the measurements W, T (m). `motion` is the change of T
// since the last call that W did not cause (the target's motion in an image error;
// zero for a tracked tip): only dynamic_broyden uses it. fixed keeps J_hat.
EstimateResult estimate(const EstimatorParams& p, EstimatorState& s, const Vec3& W, const Vec3& T,
                        const Vec3& motion = Vec3::Zero());

// broyden alone (eqs. 12-14), as the paper writes it.
EstimateResult estimate(const BroydenParams& p, EstimatorState& s, const Vec3& W, const Vec3& T);

}  // namespace keyhole::control
