#include "control/controller.hpp"

#include <cmath>

namespace keyhole::control {

ControllerParams make_params(const ControllerConfig& c, double dt) {
  ControllerParams p;
  p.type = c.type;
  p.kp = c.kp;
  p.ki = c.ki;
  p.kd = c.kd;
  p.dt = dt;
  p.broyden.alpha = c.broyden.alpha;
  p.broyden.r_eps = c.broyden.r_eps;
  p.broyden.increment = c.broyden.increment;
  return p;
}

Mat3 broyden_update(const Mat3& J, const Vec3& dW, const Vec3& dT, double alpha) {
  return J + (alpha / dW.squaredNorm()) * (dT - J * dW) * dW.transpose();
}

EstimateResult estimate(const BroydenParams& p, BroydenState& s, const Vec3& W, const Vec3& T) {
  if (!s.primed) {
    s.W_ref = W;
    s.T_ref = T;
    s.primed = true;
    return EstimateResult::primed;
  }
  const Vec3 dW = W - s.W_ref;
  const Vec3 dT = T - s.T_ref;
  EstimateResult r = EstimateResult::below_threshold;
  // eq. 14; the strict comparison also refuses dW = 0 when r_eps = 0 (eq. 13)
  if (dW.norm() > p.r_eps && dW.squaredNorm() > 0.0) {
    const Mat3 next = broyden_update(s.J_hat, dW, dT, p.alpha);
    if (next.allFinite()) {
      s.J_hat = next;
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
  }
  return r;
}

ControllerState init_controller(const ControllerParams& p, const Mat3& J_hat0, const Vec3& W0,
                                const Vec3& T0, const Vec3& delta_T, const Vec3& integral0) {
  ControllerState s;
  s.integral = integral0;
  s.est.J_hat = J_hat0;
  s.T_d = T0 + delta_T;
  s.W_d = W0;
  if (p.type == ControllerType::wrist) s.W_d = W0 + guarded_solve(J_hat0, delta_T).x;  // eq. 5
  return s;
}

Command pi_at_wrist(const ControllerParams& p, ControllerState& s, const Vec3& eps_W,
                    const Vec3& Wdot) {
  s.integral += eps_W * p.dt;
  Command c;
  c.eps_W = eps_W;
  c.f = p.kp * eps_W + p.ki * s.integral - p.kd * Wdot;
  return c;
}

Command control_locked(const ControllerParams& p, ControllerState& s, const Vec3& W,
                       const Vec3& Wdot) {
  return pi_at_wrist(p, s, s.W_d - W, Wdot);
}

Command control_adjust(const ControllerParams& p, ControllerState& s, const Vec3& W,
                       const Vec3& Wdot, const Vec3& T) {
  if (p.type == ControllerType::wrist) return pi_at_wrist(p, s, s.W_d - W, Wdot);
  // eq. 6: the tip error brought back to W through the estimate J_hat
  const SolveResult r = guarded_solve(s.est.J_hat, s.T_d - T);
  Command c = pi_at_wrist(p, s, r.x, Wdot);
  c.solve = r.kind;
  return c;
}

}  // namespace keyhole::control
