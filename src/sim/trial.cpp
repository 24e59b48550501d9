#include "sim/trial.hpp"

#include <algorithm>
#include <cmath>

namespace keyhole::sim {

const char* to_string(Status s) {
  switch (s) {
    case Status::converged: return "converged";
    case Status::not_converged: return "not_converged";
    case Status::diverged: return "diverged";
  }
  return "?";
}

namespace {
control::ControllerParams controller_params(const ControllerConfig& c, double dt) {
  control::ControllerParams p;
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
// free and locked trials hold the start: their target is T0 whatever delta_T says
Vec3 commanded(const TrialConfig& cfg) {
  return cfg.mode == Mode::adjust ? cfg.delta_T : Vec3::Zero();
}
}  // namespace

Trial::Trial(const WorldModel& model, const TrialConfig& cfg)
    : model_(model),
      cfg_(cfg),
      metrics_(model.scene.metrics.tolerance, model.T0, commanded(cfg)),
      dt_(model.scene.dt) {
  const Scene& sc = model.scene;
  robot::ApolloOptions opt;
  opt.wrist_held = sc.orifice.type == OrificeType::jacobian;
  opt.dt = dt_;
  arm_ = std::make_unique<robot::ApolloSim>(model.kin, sc.robot, sc.instrument, model.q0, opt);

  plant_.J = sc.orifice.jacobian;
  plant_.W0 = model.W0;
  plant_.T0 = model.T0;

  params_ = controller_params(cfg.controller, dt_);
  // Start from the locked mode's steady state: the integral already balances what
  // gravity compensation misses (the held wrist's moment, a scaled model), so t = 0
  // is an equilibrium and the transient is the adjust move alone.
  Vec3 integral0 = Vec3::Zero();
  if (params_.ki > 0.0) {
    const robot::Joints hold = robot::gravity_torque_full(model.kin, model.frames0);
    const Vec3 residual = hold.head<3>() - robot::gravity_compensation(model.kin, model.frames0);
    integral0 = control::guarded_solve(Mat3(params_.ki * model.J_r0.transpose()), residual).x;
  }
  if (cfg.mode != Mode::adjust) params_.type = ControllerType::tip;  // W_d = W0
  ctrl_ = control::init_controller(params_, cfg.controller.J_hat0, model.W0, model.T0,
                                   commanded(cfg), integral0);

  steps_ = std::llround(sc.duration / dt_);
  log_every_ = std::max<std::int64_t>(1, std::llround(sc.log_dt / dt_));
  divergence_ = sc.metrics.divergence.value_or(std::max(0.05, 5.0 * commanded(cfg).norm()));

  result_.name = cfg.name;
  result_.controller = cfg.controller.type;
  result_.mode = cfg.mode;
  result_.orifice = sc.orifice.type;
  result_.log.reserve(static_cast<std::size_t>(steps_ / log_every_ + 2));
  F_.setZero();
  // the t = 0 row logs the torque held before the move: the locked steady state
  tau3_ = robot::gravity_compensation(model.kin, model.frames0);
  if (cfg.mode != Mode::free) tau3_ += model.J_r0.transpose() * (params_.ki * integral0);

  // the first sample, t = 0
  if (sense()) {
    log();
  }
}

Trial::~Trial() = default;

void Trial::stop(const std::string& reason) {
  result_.status = Status::diverged;
  result_.stop_reason = reason;
  done_ = true;
}

bool Trial::sense() {
  arm_->read(q_, qd_);
  if (!q_.allFinite() || !qd_.allFinite()) {
    stop("non-finite joint state");
    return false;
  }
  robot::forward(model_.kin, q_, frames_);
  const Vec3 W = frames_.wrist();
  // the tip as the passive-joint encoders give it; with the jacobian orifice the
  // plant defines it from W
  const Vec3 T = plant_.tip(W);
  if (!W.allFinite() || !T.allFinite()) {
    stop("non-finite wrist or tip position");
    return false;
  }
  W_ = W;
  T_ = T;
  // W depends on q1..q3 only: its rate from the encoders' rates through J_r
  Wdot_ = robot::wrist_jacobian(frames_) * qd_.head<3>();
  metrics_.add(time(), T_, ctrl_.T_d);
  const auto& rb = model_.scene.robot;
  const int checked = model_.scene.orifice.type == OrificeType::jacobian ? 3 : 6;
  for (int i = 0; i < checked; ++i) {
    if (q_[i] <= rb.q_min[i] || q_[i] >= rb.q_max[i]) {
      stop("joint " + std::to_string(i + 1) + " reached its limit");
      return true;  // the state is valid: log it, then stop
    }
  }
  if (metrics_.last_error() > divergence_) {
    stop("tip error passed the divergence threshold");
  }
  return true;
}

void Trial::estimate() {
  if (cfg_.mode == Mode::adjust && params_.type == ControllerType::adaptive) {
    control::estimate(params_.broyden, ctrl_.est, W_, T_);
  }
}

void Trial::control() {
  switch (cfg_.mode) {
    case Mode::free: cmd_ = control::Command{}; break;
    case Mode::locked: cmd_ = control::control_locked(params_, ctrl_, W_, Wdot_); break;
    case Mode::adjust: cmd_ = control::control_adjust(params_, ctrl_, W_, Wdot_, T_); break;
  }
  if (cmd_.solve == control::SolveKind::damped) ++result_.damped_solves;
}

void Trial::actuate() {
  // eq. 3 / eq. 6: tau = tau_grav + J_r^T f
  const Mat3 Jr = robot::wrist_jacobian(frames_);
  tau3_ = robot::gravity_compensation(model_.kin, frames_) + Jr.transpose() * cmd_.f;
  robot::Joints tau = robot::Joints::Zero();
  tau.head<3>() = tau3_;
  arm_->actuate(tau);
}

void Trial::physics() { arm_->step(); }

void Trial::log() {
  if (k_ % log_every_ != 0 && !done_ && k_ != steps_) return;
  Sample s;
  s.t = time();
  s.W = W_;
  // the W the PI is pulling towards: W_d of the wrist law and the locked mode,
  // W + J_hat^-1 (T_d - T) for the tip laws
  if (cfg_.mode == Mode::free) {
    s.W_d = W_;
  } else if (cfg_.mode == Mode::locked || params_.type == ControllerType::wrist) {
    s.W_d = ctrl_.W_d;
  } else {
    s.W_d = W_ + control::guarded_solve(ctrl_.est.J_hat, ctrl_.T_d - T_).x;
  }
  s.T = T_;
  s.T_d = ctrl_.T_d;
  s.e = (ctrl_.T_d - T_).norm();
  s.J_hat = ctrl_.est.J_hat;
  s.tau = tau3_;
  s.F = F_;
  result_.log.push_back(s);
}

bool Trial::step() {
  if (done_) return false;
  if (k_ >= steps_) {
    done_ = true;
    return false;
  }
  estimate();
  control();
  actuate();
  physics();
  ++k_;
  const bool valid = sense();
  result_.max_orifice_force = std::max(result_.max_orifice_force, F_.norm());
  if (valid) log();
  if (k_ >= steps_) done_ = true;
  return !done_;
}

TrialResult Trial::finish() {
  while (step()) {
  }
  result_.end_time = result_.log.empty() ? 0.0 : result_.log.back().t;
  result_.metrics = metrics_.result();
  result_.final_J_hat = ctrl_.est.J_hat;
  result_.J_hat_updates = ctrl_.est.updates;
  if (result_.status != Status::diverged) {
    const bool ok = result_.metrics.convergence_time.has_value() &&
                    result_.metrics.final_error <= model_.scene.metrics.tolerance;
    result_.status = ok ? Status::converged : Status::not_converged;
  } else {
    result_.metrics.convergence_time.reset();
  }
  return std::move(result_);
}

TrialResult run_trial(const WorldModel& model, const TrialConfig& cfg) {
  Trial t(model, cfg);
  return t.finish();
}

}  // namespace keyhole::sim
