#include "control/controller.hpp"

#include <cmath>

#include "control/laws.hpp"

namespace keyhole::control {

ControllerParams make_params(const ControllerConfig& c, double dt) {
  ControllerParams p;
  p.type = c.type;
  p.kp = c.kp;
  p.ki = c.ki;
  p.kd = c.kd;
  p.dt = dt;
  p.estimator = make_estimator(c.broyden, c.estimator);
  p.estimator.dt = dt;
  return p;
}

ControllerState init_controller(const ControllerParams& p, const Mat3& J_hat0, const Vec3& W0,
                                const Vec3& T0, const Vec3& delta_T, const Vec3& integral0) {
  ControllerState s;
  s.integral = integral0;
  s.est = init_estimator(p.estimator, J_hat0);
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

void hold_integral(const ControllerParams& p, ControllerState& s, const Command& c) {
  s.integral -= c.eps_W * p.dt;
}

Command control_locked(const ControllerParams& p, ControllerState& s, const Vec3& W,
                       const Vec3& Wdot) {
  return pi_at_wrist(p, s, s.W_d - W, Wdot);
}

Command wrist_law(const ControllerParams& p, ControllerState& s, const Vec3& W, const Vec3& Wdot,
                  const Vec3&) {
  return pi_at_wrist(p, s, s.W_d - W, Wdot);
}

Command tip_law(const ControllerParams& p, ControllerState& s, const Vec3& /*W*/, const Vec3& Wdot,
                const Vec3& T) {
  // eq. 6: the tip error brought back to W through the estimate J_hat
  const SolveResult r = guarded_solve(s.est.J_hat, s.T_d - T);
  // feed-forward: the damping acts on W's velocity less the one that follows the
  // target, J_hat^-1 T_d_dot (zero for a static target: the paper's law)
  const bool ff = s.T_d_dot.squaredNorm() > 0.0;
  Command c = pi_at_wrist(p, s, r.x, ff ? Vec3(Wdot - guarded_solve(s.est.J_hat, s.T_d_dot).x) : Wdot);
  c.solve = r.kind;
  return c;
}

Command control_adjust(const ControllerParams& p, ControllerState& s, const Vec3& W,
                       const Vec3& Wdot, const Vec3& T) {
  const AdjustLaw f = law(p.type).adjust;
  return f ? f(p, s, W, Wdot, T) : Command{};
}

}  // namespace keyhole::control
