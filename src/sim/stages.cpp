#include "sim/stages.hpp"

#include <cmath>

#include "control/laws.hpp"

namespace keyhole::sim::stage {

void stop(TrialData& d, const std::string& reason) {
  d.result.status = Status::diverged;
  d.result.stop_reason = reason;
  d.clock.done = true;
}

bool sense(const WorldModel& m, TrialData& d) {
  ArmData& a = d.arm;
  a.sim->read(a.q, a.qd);
  if (!a.q.allFinite() || !a.qd.allFinite()) {
    stop(d, "non-finite joint state");
    return false;
  }
  if (!kinematics(m, d)) return false;
  if (d.clock.settling) return true;

  // Nothing non-finite is measured: an error that overflows (|T_d - T| of a huge but
  // finite T) ends the trial here, before it reaches the metrics.
  if (!std::isfinite((d.control.state.T_d - a.T).norm())) {
    stop(d, "the tip error overflowed");
    return false;
  }
  TargetData& g = d.target;
  if (g.tracked) {
    // the target's truth at this instant: what the metrics judge the tip against
    const Vec3 before = g.truth;
    g.truth = g.center + target_offset(m, d);
    // a tissue target's velocity from its last step (the network has no velocities)
    g.velocity = target::kind_of(d.cfg.target.type).follows_tissue() ? Vec3((g.truth - before) / d.clock.dt)
                                                         : g.motion.velocity(d.time());
  }
  const auto& rb = m.scene.robot;
  const int checked = m.wrist_held ? 3 : 6;
  for (int i = 0; i < checked; ++i) {
    if (a.q[i] <= rb.q_min[i] || a.q[i] >= rb.q_max[i]) {
      stop(d, "joint " + std::to_string(i + 1) + " reached its limit");
      return true;  // the state is valid: log it, then stop
    }
  }
  // only a move has a target to diverge from: free and locked hold none (a hand may
  // push the free arm anywhere). The error is the one the metrics take.
  const Vec3& X = g.tracked ? g.truth : d.control.state.T_d;
  if (d.clock.mode == Mode::adjust && (X - a.T).norm() > d.clock.divergence)
    stop(d, "tip error passed the divergence threshold");
  return true;
}

bool kinematics(const WorldModel& m, TrialData& d) {
  ArmData& a = d.arm;
  robot::forward(m.kin, a.q, a.frames);
  const Vec3 W = a.frames.wrist();
  // the tip as the passive-joint encoders give it; with the jacobian orifice the
  // plant defines it from W
  const Vec3 tip_phys = robot::tip(m.kin, a.frames);
  const Vec3 T = orifice::tip(m.orifice, d.tissue.state, W, tip_phys);
  if (!W.allFinite() || !T.allFinite()) {
    stop(d, "non-finite wrist or tip position");
    return false;
  }
  a.W = W;
  a.T = T;
  // W depends on q1..q3 only: its rate from the encoders' rates through J_r
  a.J_r = robot::wrist_jacobian(a.frames);
  a.Wdot = a.J_r * a.qd.head<3>();
  orifice::Shaft& sh = d.tissue.shaft;
  sh.W = a.W;
  sh.length = (tip_phys - a.W).norm();
  sh.u = (tip_phys - a.W) / sh.length;
  sh.radius = m.scene.instrument.radius;
  sh.v_W = a.Wdot;
  sh.R = a.frames.f[6].linear();
  sh.omega.setZero();
  for (int j = 0; j < 6; ++j) sh.omega += a.frames.f[j + 1].linear().col(2) * a.qd[j];
  return true;
}

void measure(const WorldModel& m, TrialData& d) {
  // what the controller sees: the encoders (quantized, when they have a resolution)
  // and the tip's tracker (sampled, delayed, noisy, held); the truth is W, T
  measure_encoders(m, d);
  if (m.scene.sensors.tip.enabled && !d.clock.settling) d.sensed.T_m = d.sensed.tip.read(d.clock.k, d.arm.T);
}

void measure_encoders(const WorldModel& m, TrialData& d) {
  SensedData& s = d.sensed;
  const ArmData& a = d.arm;
  s.W_m = a.W;
  s.T_m = a.T;
  s.R_m = a.frames.f[6].linear();
  if (m.scene.sensors.encoders.enabled) {
    robot::Joints qm = a.q;
    s.encoders.joints({qm.data(), 6});
    robot::Frames fm;
    robot::forward(m.kin, qm, fm);
    s.W_m = fm.wrist();
    s.T_m = orifice::tip(m.orifice, d.tissue.state, s.W_m, robot::tip(m.kin, fm));
    s.R_m = fm.f[6].linear();
  }
}

void target(const WorldModel& m, TrialData& d) {
  // T_d follows the target as measured: its image (sampled, delayed, noisy, held) or,
  // without one, the truth; the feed-forward velocity is the image's last difference
  TargetData& g = d.target;
  if (!g.tracked) return;
  SensedData& s = d.sensed;
  control::ControllerState& c = d.control.state;
  if (s.probe_image) {
    // the image error in the probe's frame, brought to the robot frame through the
    // encoders' orientation of the probe: T_d - T_m is all the tip laws use, so they
    // see the image error and nothing of T. Out of view the last target is kept and
    // the arm holds where it lost it.
    const Vec3 e = s.target.read(d.clock.k, image_truth(d));
    const bool was = s.in_view;
    s.in_view = s.target.seen();
    if (s.in_view) c.T_d = s.T_m + s.R_m * e;
    else if (was) s.W_hold = s.W_m;
    return;
  }
  if (!m.scene.sensors.target.enabled) {
    c.T_d = g.truth;
    if (d.cfg.target.feed_forward) c.T_d_dot = g.velocity;
    return;
  }
  const Vec3 seen = s.target.read(d.clock.k, g.truth);
  if (d.cfg.target.feed_forward && seen != g.held) c.T_d_dot = (seen - g.held) / s.target.period_s();
  g.held = seen;
  c.T_d = seen;
}

Vec3 target_offset(const WorldModel& m, const TrialData& d) {
  if (target::kind_of(d.cfg.target.type).follows_tissue())
    return d.target.tissue_point.displacement(orifice::nodes(m.orifice, d.tissue.state));
  return d.target.motion.offset(d.time());
}

Vec3 image_truth(const TrialData& d) {
  // the target relative to the tip in the probe's (link 6's) frame
  return d.arm.frames.f[6].linear().transpose() * (d.target.truth - d.arm.T);
}

void estimate(const WorldModel&, TrialData& d) {
  ControlData& c = d.control;
  const SensedData& s = d.sensed;
  if (d.clock.mode == Mode::adjust && control::law(c.params.type).estimates) {
    if (!s.probe_image) {
      control::estimate(c.params.estimator, c.state.est, s.W_m, s.T_m);
    } else if (s.in_view) {
      // on the image error alone: T_m - T_d = -(target - T) moves as T for a still target
      control::estimate(c.params.estimator, c.state.est, s.W_m, Vec3(s.T_m - c.state.T_d));
    } else {
      // no image: the increments start again when the target is back in view
      c.state.est.primed = false;
    }
  }
  // an estimate from outside replaces the scene's for this step's law
  if (c.pending && c.pending->J_hat) c.state.est.J_hat = *c.pending->J_hat;
}

void control(const WorldModel&, TrialData& d) {
  ControlData& c = d.control;
  const SensedData& s = d.sensed;
  const Vec3& Wdot = d.arm.Wdot;
  switch (d.clock.mode) {
    case Mode::free: c.cmd = control::Command{}; break;
    case Mode::locked: c.cmd = control::control_locked(c.params, c.state, s.W_m, Wdot); break;
    case Mode::adjust:
      if (s.probe_image && !s.in_view && control::law(c.params.type).adjust &&
          c.params.type != ControllerType::wrist) {
        // the target is out of the image: the tip laws hold W where they lost it
        c.cmd = control::pi_at_wrist(c.params, c.state, s.W_hold - s.W_m, Wdot);
      } else if (control::law(c.params.type).adjust) {
        c.cmd = control::control_adjust(c.params, c.state, s.W_m, Wdot, s.T_m);
      } else if (c.pending && c.pending->f_W) {
        // an external force at W: no PI (its integral stays as it was)
        c.cmd = control::Command{};
        c.cmd.f = *c.pending->f_W;
      } else {
        // an external target for the PI at W (Trial::step checked that one was given)
        c.state.W_d = *c.pending->W_d;
        c.cmd = control::pi_at_wrist(c.params, c.state, c.state.W_d - s.W_m, Wdot);
      }
      break;
  }
  if (c.cmd.solve == control::SolveKind::damped) ++d.result.damped_solves;
}

namespace {
// the drives: at its speed limit a joint gets no torque beyond gravity compensation
// in the direction of its motion; then each torque is clipped to its limit
void saturate(const WorldModel& m, TrialData& d, const Vec3& grav) {
  const RobotConfig& rb = m.scene.robot;
  ArmData& a = d.arm;
  bool saturated = false;
  for (int j = 0; j < 3; ++j) {
    double tau = a.tau3[j];
    if (rb.speed_limit[j] > 0.0 && std::abs(a.qd[j]) >= rb.speed_limit[j] && (tau - grav[j]) * a.qd[j] > 0.0) {
      tau = grav[j];
      saturated = true;
    }
    if (rb.torque_limit[j] > 0.0 && std::abs(tau) > rb.torque_limit[j]) {
      tau = std::copysign(rb.torque_limit[j], tau);
      saturated = true;
    }
    a.tau3[j] = tau;
  }
  if (!saturated) return;
  if (d.cfg.controller.anti_windup) control::hold_integral(d.control.params, d.control.state, d.control.cmd);
  if (!d.clock.settling) d.result.time_saturated += d.clock.dt;
}
}  // namespace

void actuate(const WorldModel& m, TrialData& d) {
  // eq. 3 / eq. 6: tau = tau_grav + J_r^T f on the active joints; the wrist is passive
  ArmData& a = d.arm;
  const Vec3 grav = robot::gravity_compensation(m.kin, a.frames);
  a.tau3 = grav + a.J_r.transpose() * d.control.cmd.f;
  if (d.result.limited) saturate(m, d, grav);
  a.tau_motor.setZero();
  a.tau_motor.head<3>() = a.tau3;
}

Mat6 shaft_jacobian(const robot::Frames& f, const Vec3& W) {
  // joint j turns about z_j through o_j: W moves by z_j x (W - o_j), the shaft turns by z_j
  Mat6 J;
  for (int j = 0; j < 6; ++j) {
    const Vec3 z = f.f[j + 1].linear().col(2);
    J.col(j) << z.cross(W - f.f[j + 1].translation()), z;
  }
  return J;
}

void orifice(const WorldModel& m, TrialData& d) {
  // the tissue's step and its push on the shaft, as joint torques:
  // tau_j = z_j . (M_W + (W - o_j) x F); the kinematic plant pushes nothing
  TissueData& t = d.tissue;
  ArmData& a = d.arm;
  t.load = orifice::step(m.orifice, t.state, t.shaft, d.clock.dt);
  a.tau_orifice.setZero();
  if (t.load.has_stiffness) {
    const Mat6 J = shaft_jacobian(a.frames, a.W);
    a.K_orifice.noalias() = J.transpose() * t.load.stiffness * J;
  }
  if (t.load.F.squaredNorm() == 0.0 && t.load.M_W.squaredNorm() == 0.0) return;
  for (int j = 0; j < 6; ++j) {
    const Vec3 z = a.frames.f[j + 1].linear().col(2);
    const Vec3 o = a.frames.f[j + 1].translation();
    a.tau_orifice[j] = z.dot(t.load.M_W + (a.W - o).cross(t.load.F));
  }
  // (shaft_jacobian(a.frames, a.W)^T (F, M_W), to rounding: written out, as before)
}

void integrate(const WorldModel&, TrialData& d) {
  ArmData& a = d.arm;
  robot::Joints tau = a.tau_motor + a.tau_orifice;
  if (a.hand.squaredNorm() > 0.0) {
    // the hand pushes the instrument at its tip: tau_j = z_j . ((T - o_j) x F)
    const orifice::Shaft& sh = d.tissue.shaft;
    const Vec3 tip = sh.W + sh.length * sh.u;
    for (int j = 0; j < 6; ++j) {
      const Vec3 z = a.frames.f[j + 1].linear().col(2);
      tau[j] += z.dot((tip - a.frames.f[j + 1].translation()).cross(a.hand));
    }
  }
  a.sim->actuate(tau);
  a.sim->set_load_stiffness(d.tissue.load.has_stiffness ? &a.K_orifice : nullptr);
  a.sim->step();
}

}  // namespace keyhole::sim::stage
