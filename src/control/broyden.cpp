// Broyden's rank-one secant update (eq. 12): the paper's estimator. It is RLS with
// the gain fixed at alpha dW / |dW|^2 (see docs/estimators-sensors-targets.md): it
// corrects J only along the direction it just moved in. Its gain alpha is
// controller.broyden.alpha (the paper's name), so it has no keys of its own.
#include "control/estimator.hpp"

namespace keyhole::control {

namespace {
// eq. 12 column by column, (g r_i) dW_j: the same roundings as the matrix expression
// J + g (dT - J dW) dW^T. Columns are what J dW loads, so a J stored as columns is
// read back by the next update straight from the store buffer.
struct Columns {
  Vec3 c[3];
};
[[gnu::always_inline]] inline Columns updated_columns(const Mat3& J, const Vec3& dW, const Vec3& dT, double alpha) {
  const Vec3 r = (alpha / dW.squaredNorm()) * (dT - J * dW);
  return {{J.col(0) + r * dW[0], J.col(1) + r * dW[1], J.col(2) + r * dW[2]}};
}

bool update(const EstimatorParams& p, EstimatorState& s, const Vec3& dW, const Vec3& dT) {
  const Columns n = updated_columns(s.J_hat, dW, dT, p.broyden.alpha);
  // as all_finite, over the three columns at once
  const double zero = (n.c[0] - n.c[0]).sum() + (n.c[1] - n.c[1]).sum() + (n.c[2] - n.c[2]).sum();
  if (!(zero == 0.0)) return false;
  for (int c = 0; c < 3; ++c) s.J_hat.col(c) = n.c[c];
  return true;
}

void make(const ParamValues&, EstimatorParams&) {}
void init(const EstimatorParams&, EstimatorState&) {}
}  // namespace

Mat3 broyden_update(const Mat3& J, const Vec3& dW, const Vec3& dT, double alpha) {
  const Columns n = updated_columns(J, dW, dT, alpha);
  Mat3 next;
  for (int c = 0; c < 3; ++c) next.col(c) = n.c[c];
  return next;
}

extern const EstimatorKind broyden_estimator{EstimatorType::broyden, "broyden", {}, make, init, update};

}  // namespace keyhole::control
