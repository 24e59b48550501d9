// Dynamic Broyden (Piepmeier, McMurray & Lipkin, "Uncalibrated dynamic visual
// servoing", IEEE T-RA 20(1), 2004): the RLS form of Broyden with the target-motion
// term taken out of the increment, J += (dT - (dy/dt) dt - J dW) k^T. When T is an
// image error (target - tip), the target's own motion enters dT; a static estimator
// fits it to dW and is biased, this one is not (given the motion term).
#include "control/estimator.hpp"

namespace keyhole::control {

bool dynamic_broyden_step(const EstimatorParams& p, EstimatorState& s, const Vec3& dW,
                          const Vec3& dT) {
  return rls_on_residual(p, s, dW, dT - s.motion - s.J_hat * dW);
}

}  // namespace keyhole::control
