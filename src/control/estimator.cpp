// The family's shared parts: the table of kinds (estimators.def), parameters from a
// scene, the starting state, and eq. 14's gate with its increment rule around each
// kind's update.
#include "control/estimator.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace keyhole::control {

// each kind's row, a constant defined in its own file: the table below is constant
// too (no initialisation at run time, no guard on the lookup of every update)
#define KEYHOLE_ESTIMATOR(id, name) extern const EstimatorKind id##_estimator;
#include "scene/estimators.def"
#undef KEYHOLE_ESTIMATOR

namespace {
const EstimatorKind* const kKinds[] = {
#define KEYHOLE_ESTIMATOR(id, name) &id##_estimator,
#include "scene/estimators.def"
#undef KEYHOLE_ESTIMATOR
};
}  // namespace

std::span<const EstimatorKind* const> estimator_kinds() { return kKinds; }

const EstimatorKind& estimator_kind(EstimatorType t) {
  const auto i = static_cast<std::size_t>(t);
  if (i >= std::size(kKinds)) throw std::invalid_argument("no estimator kind " + std::to_string(i));
  return *kKinds[i];
}

EstimatorParams make_estimator(const BroydenConfig& b, const EstimatorConfig& e) {
  EstimatorParams p;
  p.type = e.type;
  p.broyden.alpha = b.alpha;
  p.broyden.r_eps = b.r_eps;
  p.broyden.increment = b.increment;
  estimator_kind(e.type).make(estimator_values(e), p);
  return p;
}

ParamValues estimator_values(const EstimatorConfig& e) {
  const auto params = estimator_kind(e.type).params;
  return e.values.of == params.data() ? e.values : param_defaults(params);
}

EstimatorConfig estimator_config(EstimatorType type) {
  EstimatorConfig e;
  e.type = type;
  e.values = param_defaults(estimator_kind(type).params);
  return e;
}

EstimatorParams estimator_params(EstimatorType type, std::initializer_list<std::pair<const char*, double>> numbers,
                                 std::initializer_list<std::pair<const char*, Mat3>> matrices,
                                 const BroydenParams& gate) {
  EstimatorConfig e = estimator_config(type);
  const auto params = estimator_kind(type).params;
  for (const auto& [key, v] : numbers) set_param(e.values, params, key, v);
  for (const auto& [key, m] : matrices) set_param(e.values, params, key, m);
  BroydenConfig b;
  b.alpha = gate.alpha;
  b.r_eps = gate.r_eps;
  b.increment = gate.increment;
  return make_estimator(b, e);
}

EstimatorState init_estimator(const EstimatorParams& p, const Mat3& J_hat0) {
  EstimatorState s;
  s.J_hat = J_hat0;
  estimator_kind(p.type).init(p, s);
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
}  // namespace

EstimateResult estimate(const EstimatorParams& p, EstimatorState& s, const Vec3& W, const Vec3& T,
                        const Vec3& motion) {
  const auto update = kKinds[static_cast<std::size_t>(p.type)]->update;  // the type is one of the table's
  if (!update) return EstimateResult::below_threshold;  // J_hat0 throughout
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
  if (passes_gate(dW, p.broyden.r_eps)) {
    if (update(p, s, dW, dT)) {
      ++s.updates;
      r = EstimateResult::updated;
    } else {
      r = EstimateResult::rejected;
    }
  }
  // consecutive: dW is always between two control iterations (the paper's rule);
  // accumulated: dW grows from the last accepted update until it passes r_eps
  if (p.broyden.increment == Increment::consecutive || r != EstimateResult::below_threshold) {
    s.W_ref = W;
    s.T_ref = T;
    s.motion.setZero();
    s.steps = 0;
  }
  return r;
}

EstimateResult estimate(const BroydenParams& p, EstimatorState& s, const Vec3& W, const Vec3& T) {
  EstimatorParams e;
  e.broyden = p;
  return estimate(e, s, W, T);
}

}  // namespace keyhole::control
