// The family's shared parts: parameters, the starting state, and eq. 14's gate with
// its increment rule around each estimator's update. `fixed` lives here too: it is
// the gate that never opens.
#include "control/estimator.hpp"

#include <cmath>

namespace keyhole::control {

EstimatorParams make_estimator(const BroydenConfig& b, const EstimatorConfig& e) {
  EstimatorParams p;
  p.type = e.type;
  p.broyden.alpha = b.alpha;
  p.broyden.r_eps = b.r_eps;
  p.broyden.increment = b.increment;
  p.lambda = e.lambda;
  p.p0 = e.p0;
  p.sigma0 = e.sigma0;
  p.Q = e.Q;
  p.R = e.R;
  return p;
}

EstimatorState init_estimator(const EstimatorParams& p, const Mat3& J_hat0) {
  EstimatorState s;
  s.J_hat = J_hat0;
  s.P = p.type == EstimatorType::kalman ? Mat3((p.sigma0 * p.sigma0) * Mat3::Identity())
                                         : Mat3(p.p0 * Mat3::Identity());
  s.Pk = (p.sigma0 * p.sigma0) * Mat9::Identity();
  s.P4 = p.p0 * Eigen::Matrix4d::Identity();
  return s;
}

namespace {
// eq. 14, |dW| > r_eps, decided on |dW|^2 against r_eps^2: the square root (the
// costliest operation of a Broyden update) is taken only within 1e-9 of the threshold,
// where rounding could tell the two comparisons apart, so the decision is the same to
// the bit. The strict comparison also refuses dW = 0 when r_eps = 0 (eq. 13).
bool passes_gate(const Vec3& dW, double r_eps) {
  const double sq = dW.squaredNorm();
  if (!(sq > 0.0)) return false;
  if (r_eps > 1e-145) {  // r_eps^2 a normal number: rounded to 1e-16 of itself
    const double t = r_eps * r_eps;
    if (sq > t * (1.0 + 1e-9)) return true;
    if (sq < t * (1.0 - 1e-9)) return false;
  }
  return std::sqrt(sq) > r_eps;
}

template <class Step>
EstimateResult gated(const BroydenParams& p, EstimatorState& s, const Vec3& W, const Vec3& T,
                     const Vec3& motion, Step step) {
  if (!s.primed) {
    s.W_ref = W;
    s.T_ref = T;
    s.motion.setZero();
    s.steps = 0;
    s.primed = true;
    return EstimateResult::primed;
  }
  s.motion += motion;
  ++s.steps;
  const Vec3 dW = W - s.W_ref;
  const Vec3 dT = T - s.T_ref;
  EstimateResult r = EstimateResult::below_threshold;
  if (passes_gate(dW, p.r_eps)) {
    if (step(dW, dT)) {
      ++s.updates;
      r = EstimateResult::updated;
    } else {
      r = EstimateResult::rejected;
    }
  }
  // consecutive: dW is always between two control iterations (the paper's rule);
  // accumulated: dW grows from the last accepted update until it passes r_eps
  if (p.increment == Increment::consecutive || r != EstimateResult::below_threshold) {
    s.W_ref = W;
    s.T_ref = T;
    s.motion.setZero();
    s.steps = 0;
  }
  return r;
}
}  // namespace

EstimateResult estimate(const BroydenParams& p, EstimatorState& s, const Vec3& W, const Vec3& T) {
  EstimatorParams e;
  e.broyden = p;
  return gated(p, s, W, T, Vec3::Zero(),
               [&](const Vec3& dW, const Vec3& dT) { return broyden_step(e, s, dW, dT); });
}

EstimateResult estimate(const EstimatorParams& p, EstimatorState& s, const Vec3& W, const Vec3& T,
                        const Vec3& motion) {
  const auto run = [&](auto step) {
    return gated(p.broyden, s, W, T, motion,
                 [&](const Vec3& dW, const Vec3& dT) { return step(p, s, dW, dT); });
  };
  switch (p.type) {
    case EstimatorType::fixed: return EstimateResult::below_threshold;  // J_hat0 throughout
    case EstimatorType::broyden: return run(broyden_step);
    case EstimatorType::rls: return run(rls_step);
    case EstimatorType::kalman: return run(kalman_step);
    case EstimatorType::dynamic_broyden: return run(dynamic_broyden_step);
  }
  return EstimateResult::below_threshold;
}

}  // namespace keyhole::control
