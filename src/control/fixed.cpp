// `fixed`: J_hat0 throughout, the gate that never opens (the tip law with a constant
// estimate: the paper's fulcrum guess, eq. 16, when J_hat0 is it).
#include "control/estimator.hpp"

namespace keyhole::control {

namespace {
void make(const ParamValues&, EstimatorParams&) {}
void init(const EstimatorParams&, EstimatorState&) {}
}  // namespace

extern const EstimatorKind fixed_estimator{EstimatorType::fixed, "fixed", {}, make, init, nullptr};

}  // namespace keyhole::control
