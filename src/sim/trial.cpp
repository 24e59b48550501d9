#include "sim/trial.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "control/laws.hpp"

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
// free and locked trials hold the start: their target is T0 whatever delta_T says
Vec3 commanded(const TrialConfig& cfg) {
  return cfg.mode == Mode::adjust ? cfg.delta_T : Vec3::Zero();
}
// smooth 0 -> 1 over [0, 1] (zero velocity at both ends)
double ramp(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}
}  // namespace

void Trial::build(const robot::Joints& q) {
  const Scene& sc = model_.scene;
  robot::ApolloOptions opt;
  opt.wrist_held = model_.wrist_held;
  opt.dt = dt_;
  arm_ = std::make_unique<robot::ApolloSim>(model_.kin, sc.robot, sc.instrument, q, opt);
  tissue_ = orifice::initial_state(model_.orifice);
  tau_motor_.setZero();
  tau_orifice_.setZero();
  plant_.J = sc.orifice.jacobian;
  plant_.W0 = model_.W0;
  plant_.T0 = model_.T0;
}

namespace {
// a non-owning handle for the synchronous calls whose caller keeps the model alive
std::shared_ptr<const WorldModel> borrowed(const WorldModel& m) {
  return std::shared_ptr<const WorldModel>(std::shared_ptr<const WorldModel>(), &m);
}
}  // namespace

Trial::Trial(std::shared_ptr<const WorldModel> model_ptr, TrialConfig cfg_in, const LogPolicy& log,
             std::optional<std::uint64_t> seed)
    : model_ptr_(std::move(model_ptr)), model_(*model_ptr_), cfg_(std::move(cfg_in)),
      seed_(seed.value_or(model_.scene.seed)), mode_(Mode::locked), dt_(model_.scene.dt),
      log_policy_(log) {
  result_.limited = model_.scene.robot.limited();
  const WorldModel& model = model_;
  const TrialConfig& cfg = cfg_;
  const Scene& sc = model.scene;
  build(model.q0);
  params_ = control::make_params(cfg.controller, dt_);
  // an image in the probe's frame gives the error alone: dynamic Broyden must fit the
  // target's motion itself
  probe_image_ = sc.sensors.target.enabled && sc.sensors.target.frame == SensorFrame::probe;
  params_.estimator.drift = probe_image_;
  // Start from the locked mode's steady state: the integral already balances what
  // gravity compensation misses (the held wrist's moment, a scaled model), so t = 0
  // is an equilibrium and the transient is the adjust move alone. With a physical
  // orifice the tissue's share is found by settling.
  Vec3 integral0 = Vec3::Zero();
  if (params_.ki > 0.0 && model.wrist_held) {
    const robot::Joints hold = robot::gravity_torque_full(model.kin, model.frames0);
    const Vec3 residual = hold.head<3>() - robot::gravity_compensation(model.kin, model.frames0);
    integral0 = control::guarded_solve(Mat3(params_.ki * model.J_r0.transpose()), residual).x;
  }
  ctrl_ = control::init_controller(params_, cfg.controller.J_hat0, model.W0, model.T0,
                                   Vec3::Zero(), integral0);
  // the torque held before the move: the locked steady state
  tau3_ = robot::gravity_compensation(model.kin, model.frames0) +
          model.J_r0.transpose() * (params_.ki * integral0);

  settling_ = true;
  sense();
  measure();
  if (!done_ && (sc.settle > 0.0 || cfg.start_offset.squaredNorm() > 0.0)) {
    if (model.orifice.network()) settle_to_rest(sc.settle, cfg.start_offset);
    else settle(sc.settle, cfg.start_offset);
  }
  settling_ = false;
  start_clock();
}

Trial::Trial(std::shared_ptr<const WorldModel> model_ptr, TrialConfig cfg_in, const Snapshot& from,
             const Vec3& W_hold, const control::ControllerParams& gains)
    : model_ptr_(std::move(model_ptr)), model_(*model_ptr_), cfg_(std::move(cfg_in)),
      seed_(model_.scene.seed), mode_(Mode::locked), dt_(model_.scene.dt) {
  build(from.q);
  arm_->set_state(from.q, from.qd);
  tissue_ = from.tissue;
  params_ = gains;
  params_.dt = dt_;
  params_.type = ControllerType::tip;
  const Vec3 integral = params_.ki > 0.0 ? Vec3(from.f_integral / params_.ki) : Vec3::Zero();
  ctrl_ = control::init_controller(params_, Mat3::Identity(), W_hold, Vec3::Zero(), Vec3::Zero(), integral);
  ctrl_.W_d = W_hold;
  tau3_.setZero();
  settling_ = true;  // no metrics, no divergence: this is a measurement hold
  sense();
  measure();
  steps_ = std::numeric_limits<std::int64_t>::max();
}

Trial::~Trial() = default;

// Switches to the stiff hold of settling (the probe measurement's gains), keeping the
// integral force ki * int(eps) across the change of ki; returns the trial's gains.
control::ControllerParams Trial::enter_hold() {
  const control::ControllerParams trial_params = params_;
  params_ = probe_hold_gains();
  params_.dt = dt_;
  params_.type = ControllerType::tip;
  ctrl_.integral *= trial_params.ki > 0.0 ? trial_params.ki / params_.ki : 0.0;
  return trial_params;
}

void Trial::settle(double duration, const Vec3& offset) {
  // Positioning before the trial, as the urologist does before locking: W is held
  // stiffly (the probe measurement's gains) and moved smoothly to W0 + offset over
  // the first half, so the arm, the wrist and the tissue come to rest there. The
  // trial's PI then takes over with the same integral force.
  const control::ControllerParams trial_params = enter_hold();
  const Vec3 W_start = model_.W0;
  const std::int64_t n = std::max<std::int64_t>(1, std::llround(duration / dt_));
  for (std::int64_t i = 1; i <= n && !done_; ++i) {
    ctrl_.W_d = W_start + ramp(2.0 * static_cast<double>(i) / static_cast<double>(n)) * offset;
    control();
    actuate();
    orifice();
    integrate();
    sense();
    measure();
  }
  ctrl_.W_d = W_start + offset;
  ctrl_.integral *= trial_params.ki > 0.0 ? params_.ki / trial_params.ki : 0.0;
  params_ = trial_params;
  result_.settle_time = static_cast<double>(n) * dt_;
}

void Trial::settle_to_rest(double cap, const Vec3& offset) {
  // The stiff hold of settle(), moved to W0 + offset over min(1 s, cap / 2), then held
  // until at rest. The tissue is put at its relaxed rest for the probe where it is (a
  // quasi-static solve: creep arms relaxed, friction springs unloaded) at the start
  // and every 0.1 s after the move: the arm then finds its balance on the long-term
  // stiffness in a few cycles (the mismatch shrinks by 1 - E_inf / E0 a cycle), so a
  // creep of seconds costs no seconds of settling. At rest: over `hold`, the tip's
  // mean speed across each cycle and the network's rate at its end stay below the
  // thresholds.
  const control::ControllerParams trial_params = enter_hold();
  const SettleConfig& rest = model_.scene.settle_rest;
  const Vec3 W_start = model_.W0;
  const std::int64_t cap_n = std::max<std::int64_t>(1, std::llround(cap / dt_));
  const std::int64_t ramp_n = std::max<std::int64_t>(1, std::llround(std::min(1.0, 0.5 * cap) / dt_));
  const std::int64_t cycle_n = std::max<std::int64_t>(1, std::llround(0.1 / dt_));
  const int quiet_needed = std::max(1, static_cast<int>(std::ceil(rest.hold / (cycle_n * dt_) - 1e-9)));
  orifice::relax(model_.orifice, tissue_, shaft_);
  std::int64_t i = 0;
  int quiet = 0;
  Vec3 T_cycle = T_;
  while (i < cap_n && !done_) {
    ++i;
    ctrl_.W_d = W_start + ramp(static_cast<double>(i) / static_cast<double>(ramp_n)) * offset;
    control();
    actuate();
    orifice();
    integrate();
    sense();
    measure();
    if (i >= ramp_n && (i - ramp_n) % cycle_n == 0) {
      const double speed = (T_ - T_cycle).norm() / (static_cast<double>(cycle_n) * dt_);
      const bool still = i > ramp_n && speed < rest.tip_speed && load_.node_rate < rest.network_rate;
      quiet = still ? quiet + 1 : 0;
      T_cycle = T_;
      if (quiet >= quiet_needed) break;
      orifice::relax(model_.orifice, tissue_, shaft_);
    }
  }
  result_.settle_time = static_cast<double>(i) * dt_;
  // hand the whole held force to the trial's PI (its integral), so t = 0 starts from
  // the force balance the hold reached
  const Vec3 held = params_.ki * ctrl_.integral + params_.kp * (ctrl_.W_d - Wm_);
  ctrl_.integral = trial_params.ki > 0.0 ? Vec3(held / trial_params.ki) : Vec3::Zero();
  ctrl_.W_d = Wm_;
  params_ = trial_params;
}

void Trial::start_clock() {
  const Scene& sc = model_.scene;
  k_ = 0;
  mode_ = cfg_.mode;
  // t = 0 is wherever settling left the arm: the plant and the targets start there
  plant_.W0 = W_;
  plant_.T0 = T_;
  control::ControllerParams p = params_;
  if (cfg_.mode != Mode::adjust) p.type = ControllerType::tip;  // W_d = W0
  const Vec3 integral = ctrl_.integral;
  ctrl_ = control::init_controller(p, cfg_.controller.J_hat0, W_, T_, commanded(cfg_), integral);
  result_.measured = logs_measurements(sc);
  target_ = TargetMotion(cfg_.target);
  target_center_ = ctrl_.T_d;
  tracked_ = cfg_.mode == Mode::adjust && (target_.moves() || sc.sensors.target.enabled);
  // a tissue target is tied to the network as it lies at t = 0
  if (cfg_.target.type == TargetType::tissue)
    tissue_point_ = TissuePoint(tissue_.x, target_center_ + cfg_.target.point, cfg_.target.nodes);
  target_true_ = target_center_ + target_offset();
  target_velocity_ = target_.velocity(0.0);
  if (tracked_) {
    tracking_ = TrackingAccumulator(sc.metrics.tolerance, sc.duration);
    if (sc.sensors.target.enabled) {
      target_sensor_ = PositionSensor(sc.sensors.target, dt_, {seed_, noise_trial_id(cfg_), kStreamTarget});
      target_sensor_.start(0, probe_image_ ? image_truth() : target_true_);
      in_view_ = target_sensor_.seen();
      W_hold_ = Wm_;
      if (probe_image_ && sc.sensors.target.fov.shape != FovShape::none) result_.time_out_of_view = 0.0;
    }
    target_held_ = sc.sensors.target.enabled ? target_sensor_.held() : target_true_;
  }
  if (sc.sensors.tip.enabled) {
    tip_sensor_ = PositionSensor(sc.sensors.tip, dt_, {seed_, noise_trial_id(cfg_), kStreamTip});
    tip_sensor_.start(0, T_);
  }
  measure();
  target();
  metrics_ = MetricsAccumulator(sc.metrics.tolerance, T_, commanded(cfg_));
  steps_ = std::llround(sc.duration / dt_);
  log_every_ = std::max<std::int64_t>(1, std::llround(sc.log_dt / dt_));
  if (sc.probe_dt > 0.0) probe_every_ = std::max<std::int64_t>(1, std::llround(sc.probe_dt / dt_));
  result_.probed = probe_every_ > 0;
  divergence_ = sc.metrics.divergence.value_or(std::max(0.05, 5.0 * commanded(cfg_).norm()));

  result_.name = cfg_.name;
  result_.campaign = cfg_.campaign;
  result_.controller = cfg_.controller.type;
  result_.mode = cfg_.mode;
  result_.orifice = sc.orifice.type;
  const std::int64_t rows = steps_ / log_every_ + 2;
  if (log_policy_.max_kept > 0 && !log_policy_.recent) {
    const auto cap = static_cast<std::int64_t>(log_policy_.max_kept);
    keep_every_ = std::max<std::int64_t>(1, (rows + cap - 1) / cap);
  }
  if (log_policy_.max_kept == 0 || !log_policy_.recent)
    result_.log.reserve(static_cast<std::size_t>(rows / keep_every_ + 2));
  if (sc.render.enabled) {
    for (double t : sc.render.times) capture_steps_.push_back(std::llround(t / dt_));
    for (double t : video_frame_times(sc)) capture_steps_.push_back(std::llround(t / dt_));
    std::sort(capture_steps_.begin(), capture_steps_.end());
    // a snapshot and a frame (or slow-motion frames) on one step: one capture
    capture_steps_.erase(std::unique(capture_steps_.begin(), capture_steps_.end()), capture_steps_.end());
  }
  if (!done_) {
    metrics_.add(0.0, T_, tracked_ ? target_true_ : ctrl_.T_d);
    if (tracked_) tracking_.add(0.0, target_true_ - T_, target_velocity_);
    if (probe_every_) probe_now();
    log();
    capture();
  }
}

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
  if (!kinematics()) return false;
  if (settling_) return true;

  // Nothing non-finite is measured: an error that overflows (|T_d - T| of a huge but
  // finite T) ends the trial here, before it reaches the metrics.
  if (!std::isfinite((ctrl_.T_d - T_).norm())) {
    stop("the tip error overflowed");
    return false;
  }
  if (tracked_) {
    // the target's truth at this instant: what the metrics judge the tip against
    const Vec3 before = target_true_;
    target_true_ = target_center_ + target_offset();
    // a tissue target's velocity from its last step (the network has no velocities)
    target_velocity_ = cfg_.target.type == TargetType::tissue ? Vec3((target_true_ - before) / dt_)
                                                              : target_.velocity(time());
    tracking_.add(time(), target_true_ - T_, target_velocity_);
  }
  metrics_.add(time(), T_, tracked_ ? target_true_ : ctrl_.T_d);
  const auto& rb = model_.scene.robot;
  const int checked = model_.wrist_held ? 3 : 6;
  for (int i = 0; i < checked; ++i) {
    if (q_[i] <= rb.q_min[i] || q_[i] >= rb.q_max[i]) {
      stop("joint " + std::to_string(i + 1) + " reached its limit");
      return true;  // the state is valid: log it, then stop
    }
  }
  // only a move has a target to diverge from: free and locked hold none (a hand may
  // push the free arm anywhere)
  if (mode_ == Mode::adjust && metrics_.last_error() > divergence_)
    stop("tip error passed the divergence threshold");
  return true;
}

bool Trial::kinematics() {
  robot::forward(model_.kin, q_, frames_);
  const Vec3 W = frames_.wrist();
  // the tip as the passive-joint encoders give it; with the jacobian orifice the
  // plant defines it from W
  const Vec3 tip_phys = robot::tip(model_.kin, frames_);
  const Vec3 T = model_.orifice.physical() ? tip_phys : plant_.tip(W);
  if (!W.allFinite() || !T.allFinite()) {
    stop("non-finite wrist or tip position");
    return false;
  }
  W_ = W;
  T_ = T;
  // W depends on q1..q3 only: its rate from the encoders' rates through J_r
  J_r_ = robot::wrist_jacobian(frames_);
  Wdot_ = J_r_ * qd_.head<3>();
  shaft_.W = W_;
  shaft_.length = (tip_phys - W_).norm();
  shaft_.u = (tip_phys - W_) / shaft_.length;
  shaft_.radius = model_.scene.instrument.radius;
  shaft_.v_W = Wdot_;
  shaft_.R = frames_.f[6].linear();
  shaft_.omega.setZero();
  for (int j = 0; j < 6; ++j) shaft_.omega += frames_.f[j + 1].linear().col(2) * qd_[j];
  return true;
}

void Trial::measure() {
  // what the controller sees: the encoders (quantized, when they have a resolution)
  // and the tip's tracker (sampled, delayed, noisy, held); the truth is W_, T_
  measure_encoders();
  const SensorsConfig& sn = model_.scene.sensors;
  if (sn.tip.enabled && !settling_) Tm_ = tip_sensor_.read(k_, T_);
}

void Trial::measure_encoders() {
  const SensorsConfig& sn = model_.scene.sensors;
  Wm_ = W_;
  Tm_ = T_;
  R_m_ = frames_.f[6].linear();
  if (sn.encoder_resolution > 0.0) {
    const double r = sn.encoder_resolution;
    robot::Joints qm;
    for (int j = 0; j < 6; ++j) qm[j] = r * std::round(q_[j] / r);
    robot::Frames fm;
    robot::forward(model_.kin, qm, fm);
    Wm_ = fm.wrist();
    Tm_ = model_.orifice.physical() ? robot::tip(model_.kin, fm) : plant_.tip(Wm_);
    R_m_ = fm.f[6].linear();
  }
}

void Trial::target() {
  // T_d follows the target as measured: its image (sampled, delayed, noisy, held) or,
  // without one, the truth; the feed-forward velocity is the image's last difference
  if (!tracked_) return;
  const SensorConfig& img = model_.scene.sensors.target;
  if (probe_image_) {
    // the image error in the probe's frame, brought to the robot frame through the
    // encoders' orientation of the probe: T_d - T_m is all the tip laws use, so they
    // see the image error and nothing of T. Out of view the last target is kept and
    // the arm holds where it lost it.
    const Vec3 e = target_sensor_.read(k_, image_truth());
    const bool was = in_view_;
    in_view_ = target_sensor_.seen();
    if (in_view_) ctrl_.T_d = Tm_ + R_m_ * e;
    else if (was) W_hold_ = Wm_;
    return;
  }
  if (!img.enabled) {
    ctrl_.T_d = target_true_;
    if (cfg_.target.feed_forward) ctrl_.T_d_dot = target_velocity_;
    return;
  }
  const Vec3 seen = target_sensor_.read(k_, target_true_);
  if (cfg_.target.feed_forward && seen != target_held_)
    ctrl_.T_d_dot = (seen - target_held_) / target_sensor_.period_s();
  target_held_ = seen;
  ctrl_.T_d = seen;
}

Vec3 Trial::target_offset() const {
  if (cfg_.target.type == TargetType::tissue) return tissue_point_.displacement(tissue_.x);
  return target_.offset(time());
}

Vec3 Trial::image_truth() const {
  // the target relative to the tip in the probe's (link 6's) frame
  return frames_.f[6].linear().transpose() * (target_true_ - T_);
}

void Trial::estimate() {
  if (mode_ == Mode::adjust && control::law(params_.type).estimates) {
    if (!probe_image_) {
      control::estimate(params_.estimator, ctrl_.est, Wm_, Tm_);
    } else if (in_view_) {
      // on the image error alone: T_m - T_d = -(target - T) moves as T for a still target
      control::estimate(params_.estimator, ctrl_.est, Wm_, Vec3(Tm_ - ctrl_.T_d));
    } else {
      // no image: the increments start again when the target is back in view
      ctrl_.est.primed = false;
    }
  }
  // an estimate from outside replaces the scene's for this step's law
  if (pending_ && pending_->J_hat) ctrl_.est.J_hat = *pending_->J_hat;
}

void Trial::control() {
  switch (mode_) {
    case Mode::free: cmd_ = control::Command{}; break;
    case Mode::locked: cmd_ = control::control_locked(params_, ctrl_, Wm_, Wdot_); break;
    case Mode::adjust:
      if (probe_image_ && !in_view_ && control::law(params_.type).adjust &&
          params_.type != ControllerType::wrist) {
        // the target is out of the image: the tip laws hold W where they lost it
        cmd_ = control::pi_at_wrist(params_, ctrl_, W_hold_ - Wm_, Wdot_);
      } else if (control::law(params_.type).adjust) {
        cmd_ = control::control_adjust(params_, ctrl_, Wm_, Wdot_, Tm_);
      } else if (pending_ && pending_->f_W) {
        // an external force at W: no PI (its integral stays as it was)
        cmd_ = control::Command{};
        cmd_.f = *pending_->f_W;
      } else {
        // an external target for the PI at W (step() checked that one was given)
        ctrl_.W_d = *pending_->W_d;
        cmd_ = control::pi_at_wrist(params_, ctrl_, ctrl_.W_d - Wm_, Wdot_);
      }
      break;
  }
  if (cmd_.solve == control::SolveKind::damped) ++result_.damped_solves;
}

bool Trial::needs_command() const {
  return mode_ == Mode::adjust && !settling_ && !control::law(params_.type).adjust;
}

void Trial::set_command(const ExternalCommand& c) {
  if (c.f_W && c.W_d) throw std::invalid_argument("give f_W or W_d, not both");
  if (c.f_W && !c.f_W->allFinite()) throw std::invalid_argument("f_W is not finite");
  if (c.W_d && !c.W_d->allFinite()) throw std::invalid_argument("W_d is not finite");
  if (c.J_hat && !c.J_hat->allFinite()) throw std::invalid_argument("J_hat is not finite");
  pending_ = c;
}

void Trial::actuate() {
  // eq. 3 / eq. 6: tau = tau_grav + J_r^T f on the active joints; the wrist is passive
  const Vec3 grav = robot::gravity_compensation(model_.kin, frames_);
  tau3_ = grav + J_r_.transpose() * cmd_.f;
  if (result_.limited) saturate(grav);
  tau_motor_.setZero();
  tau_motor_.head<3>() = tau3_;
}

void Trial::saturate(const Vec3& grav) {
  // the drives: at its speed limit a joint gets no torque beyond gravity compensation
  // in the direction of its motion; then each torque is clipped to its limit
  const RobotConfig& rb = model_.scene.robot;
  bool saturated = false;
  for (int j = 0; j < 3; ++j) {
    double tau = tau3_[j];
    if (rb.speed_limit[j] > 0.0 && std::abs(qd_[j]) >= rb.speed_limit[j] && (tau - grav[j]) * qd_[j] > 0.0) {
      tau = grav[j];
      saturated = true;
    }
    if (rb.torque_limit[j] > 0.0 && std::abs(tau) > rb.torque_limit[j]) {
      tau = std::copysign(rb.torque_limit[j], tau);
      saturated = true;
    }
    tau3_[j] = tau;
  }
  if (!saturated) return;
  if (cfg_.controller.anti_windup) control::hold_integral(params_, ctrl_, cmd_);
  if (!settling_) result_.time_saturated += dt_;
}

void Trial::orifice() {
  // the tissue's step and its push on the shaft, as joint torques:
  // tau_j = z_j . (M_W + (W - o_j) x F); the kinematic plant pushes nothing
  load_ = orifice::step(model_.orifice, tissue_, shaft_, dt_);
  tau_orifice_.setZero();
  if (load_.F.squaredNorm() == 0.0 && load_.M_W.squaredNorm() == 0.0) return;
  for (int j = 0; j < 6; ++j) {
    const Vec3 z = frames_.f[j + 1].linear().col(2);
    const Vec3 o = frames_.f[j + 1].translation();
    tau_orifice_[j] = z.dot(load_.M_W + (W_ - o).cross(load_.F));
  }
}

void Trial::integrate() {
  robot::Joints tau = tau_motor_ + tau_orifice_;
  if (hand_.squaredNorm() > 0.0) {
    // the hand pushes the instrument at its tip: tau_j = z_j . ((T - o_j) x F)
    const Vec3 tip = shaft_.W + shaft_.length * shaft_.u;
    for (int j = 0; j < 6; ++j) {
      const Vec3 z = frames_.f[j + 1].linear().col(2);
      tau[j] += z.dot((tip - frames_.f[j + 1].translation()).cross(hand_));
    }
  }
  arm_->actuate(tau);
  arm_->step();
}

void Trial::set_mode(Mode m) {
  if (m == Mode::locked) ctrl_.W_d = W_;
  if (m != Mode::adjust) ctrl_.T_d = T_;
  mode_ = m;
}

void Trial::command(const Vec3& delta_T) {
  ctrl_.T_d = T_ + delta_T;
  target_center_ = ctrl_.T_d;
  divergence_ = std::max(divergence_, 5.0 * delta_T.norm());
  // eq. 5 from here for the wrist law; the tip laws only need T_d
  ctrl_.W_d = W_ + control::guarded_solve(ctrl_.est.J_hat, delta_T).x;
  mode_ = Mode::adjust;
}

void Trial::push(const Vec3& F) { hand_ = F; }

void Trial::unlimited() { steps_ = std::numeric_limits<std::int64_t>::max(); }

Capture Trial::capture_now() const {
  Capture c;
  c.t = time();
  c.q = q_;
  c.nodes = tissue_.x;
  c.W = W_;
  c.T = T_;
  c.T_d = ctrl_.T_d;
  c.F = load_.F;
  return c;
}

void Trial::log() {
  if (k_ % log_every_ != 0 && !done_ && k_ != steps_) return;
  Sample s;
  s.t = time();
  s.W = W_;
  // the W the PI is pulling towards: W_d of the wrist law and the locked mode,
  // W + J_hat^-1 (T_d - T) for the tip laws
  if (mode_ == Mode::free) {
    s.W_d = W_;
  } else if (mode_ == Mode::locked || params_.type == ControllerType::wrist) {
    s.W_d = ctrl_.W_d;
  } else if (probe_image_ && !in_view_) {
    s.W_d = W_hold_;  // the hold while the target is out of view
  } else if (!control::law(params_.type).adjust) {
    // an external command: its W target, or none (W itself) under a force
    s.W_d = pending_ && pending_->f_W ? Wm_ : ctrl_.W_d;
  } else {
    s.W_d = Wm_ + control::guarded_solve(ctrl_.est.J_hat, ctrl_.T_d - Tm_).x;
  }
  s.W_m = Wm_;
  s.T_m = Tm_;
  s.X = tracked_ ? target_true_ : ctrl_.T_d;
  s.T = T_;
  s.T_d = ctrl_.T_d;
  s.e = (ctrl_.T_d - T_).norm();
  s.J_hat = ctrl_.est.J_hat;
  s.tau = tau3_;
  s.F = load_.F;
  s.q = q_;
  const Vec3 a = model_.scene.orifice.axis.normalized();
  const Vec3 err = ctrl_.T_d - T_;
  s.e_axial = err.dot(a);
  s.e_lateral = (err - s.e_axial * a).norm();
  if (probe_) s.J_p = probe_->J;
  // Nothing non-finite is written: the first such sample ends the trial instead.
  if (!(std::isfinite(s.e) && s.W_d.allFinite() && s.J_hat.allFinite() && s.tau.allFinite() &&
        s.F.allFinite() && s.J_p.allFinite())) {
    stop("a logged value is not finite (W_d, J_hat, tau, F or the probed J overflowed)");
    return;
  }
  if (log_policy_.sink) log_policy_.sink->write(s);
  auto& kept = result_.log;
  if (log_policy_.recent && log_policy_.max_kept > 0) {
    if (kept.size() >= 2 * log_policy_.max_kept)
      kept.erase(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(log_policy_.max_kept));
    kept.push_back(s);
  } else if (rows_ % keep_every_ == 0) {
    kept.push_back(s);
    unkept_.reset();
  } else {
    unkept_ = s;
  }
  ++rows_;
}

bool Trial::step() {
  if (done_) {
    pending_.reset();
    return false;
  }
  if (k_ >= steps_) {
    done_ = true;
    pending_.reset();
    return false;
  }
  if (needs_command() && !(pending_ && (pending_->f_W || pending_->W_d)))
    throw std::logic_error("controller.type external: the step needs a command (a force f_W or a wrist target W_d)");
  estimate();
  control();
  actuate();
  orifice();
  integrate();
  ++k_;
  const bool valid = sense();
  if (valid) {
    measure();
    target();
  }
  if (!settling_) {
    result_.max_orifice_force = std::max(result_.max_orifice_force, load_.F.norm());
    result_.peak_contact_pressure = std::max(result_.peak_contact_pressure, load_.peak_pressure);
    result_.peak_strain = std::max(result_.peak_strain, load_.peak_strain);
    if (load_.F.norm() > model_.scene.metrics.force_limit) result_.time_over_force_limit += dt_;
    // the true target outside the field of view at the step's end (what the image
    // would see without latency): the step counts
    // (counted in steps, so that 6.22 s reads 6.22, not a sum of 6220 roundings)
    if (valid && result_.time_out_of_view && !in_view(model_.scene.sensors.target.fov, image_truth()))
      *result_.time_out_of_view = static_cast<double>(++out_of_view_steps_) * dt_;
    if (valid) {
      // the last sample is probed too, so the final J_hat has a J to compare with
      if (probe_every_ && (k_ % probe_every_ == 0 || k_ >= steps_ || done_)) probe_now();
      log();
      capture();
    }
  }
  if (k_ >= steps_) done_ = true;
  pending_.reset();
  return !done_;
}

void Trial::capture() {
  while (next_capture_ < capture_steps_.size() && capture_steps_[next_capture_] <= k_) {
    if (capture_steps_[next_capture_] == k_) result_.captures.push_back(capture_now());
    ++next_capture_;
  }
}

void Trial::probe_now() {
  // the holds run on their own Trials built from a snapshot: nothing of this one moves
  probe_ = measure_jacobian(model_ptr_, cfg_, snapshot());
  probe_t_ = time();
}

Snapshot Trial::snapshot() const {
  Snapshot s;
  s.q = q_;
  s.qd = qd_;
  s.tissue = tissue_;
  s.f_integral = params_.ki * ctrl_.integral;
  s.integral = ctrl_.integral;
  s.ki = params_.ki;
  return s;
}

void Trial::check_joint_state(const robot::Joints& q, const robot::Joints& qd) const {
  if (done_) throw std::logic_error("the trial has ended: its state can no longer be set");
  if (!q.allFinite()) throw std::invalid_argument("q: not finite");
  if (!qd.allFinite()) throw std::invalid_argument("qdot: not finite");
  const RobotConfig& rb = model_.scene.robot;
  const int free = model_.wrist_held ? 3 : 6;
  for (int i = 0; i < free; ++i) {
    if (!(q[i] > rb.q_min[i] && q[i] < rb.q_max[i]))
      throw std::invalid_argument("q[" + std::to_string(i) + "]: " + std::to_string(q[i]) +
                                  " rad is not inside joint " + std::to_string(i + 1) + "'s limits (" +
                                  std::to_string(rb.q_min[i]) + ", " + std::to_string(rb.q_max[i]) + ")");
  }
  // the jacobian plant holds the passive joints where they are
  for (int i = free; i < 6; ++i) {
    if (q[i] != q_[i] || qd[i] != 0.0)
      throw std::invalid_argument("q[" + std::to_string(i) + "], qdot[" + std::to_string(i) + "]: joint " +
                                  std::to_string(i + 1) +
                                  " is held by the scene's orifice (the jacobian plant): keep its q, qdot 0");
  }
}

// the kinematics and the encoders follow at once (measure_encoders() also sets T_m
// from them: a tracker's next reading comes with the next step)
void Trial::place_joints(const robot::Joints& q, const robot::Joints& qd) {
  arm_->set_state(q, qd);
  arm_->read(q_, qd_);
  kinematics();
  measure_encoders();
}

void Trial::set_state(const robot::Joints& q, const robot::Joints& qd) {
  check_joint_state(q, qd);
  place_joints(q, qd);
}

void Trial::restore(const Snapshot& s) {
  check_joint_state(s.q, s.qd);
  const orifice::OrificeState& t = s.tissue;
  if (t.x.size() != tissue_.x.size() || t.touching.size() != tissue_.touching.size() ||
      t.q_spring.size() != tissue_.q_spring.size())
    throw std::invalid_argument("snapshot: its tissue is not this model's (" + std::to_string(t.x.size()) +
                                " nodes, this one has " + std::to_string(tissue_.x.size()) + ")");
  if (!s.f_integral.allFinite() || !s.integral.allFinite())
    throw std::invalid_argument("snapshot: its integral is not finite");
  tissue_ = t;
  ctrl_.integral = s.ki == params_.ki ? s.integral
                   : params_.ki > 0.0  ? Vec3(s.f_integral / params_.ki)
                                       : Vec3::Zero();
  place_joints(s.q, s.qd);
}

double Trial::energy() const {
  double v = 0.0;
  const auto& kin = model_.kin;
  for (int k = 0; k < 6; ++k) v -= kin.links[k].mass * kin.gravity.dot(frames_.f[k + 1] * kin.links[k].com);
  v -= kin.instrument_mass * kin.gravity.dot(frames_.f[6] * kin.instrument_com);
  return v + arm_->kinetic_energy() + orifice::energy(model_.orifice, tissue_, shaft_);
}

void Trial::complete(TrialResult& r, const std::optional<Sample>& unkept) const {
  if (tracked_) r.tracking = tracking_.result();
  if (unkept) r.log.push_back(*unkept);  // the last row is always kept
  r.end_time = r.log.empty() ? 0.0 : r.log.back().t;
  r.metrics = metrics_.result();
  r.final_J_hat = ctrl_.est.J_hat;
  r.J_hat_updates = ctrl_.est.updates;
  if (probe_every_ && probe_) {
    r.probe_final = probe_;
    r.probe_final_t = probe_t_;
  }
  if (r.status != Status::diverged) {
    const bool ok = r.metrics.convergence_time.has_value() &&
                    r.metrics.final_error <= model_.scene.metrics.tolerance;
    r.status = ok ? Status::converged : Status::not_converged;
  } else {
    r.metrics.convergence_time.reset();
    for (auto& c : r.metrics.convergence_at) c.reset();
  }
}

TrialResult Trial::finish() {
  while (step()) {
  }
  complete(result_, unkept_);
  unkept_.reset();
  return std::move(result_);
}

TrialResult Trial::result() const {
  TrialResult r = result_;
  complete(r, unkept_);
  return r;
}

TrialResult run_trial(const WorldModel& model, const TrialConfig& cfg, const LogPolicy& log,
                      const std::atomic<bool>* cancel) {
  Trial t(borrowed(model), cfg, log);
  Probe p;
  const bool measured = !t.done();
  // with output.probe_dt the trial probed t = 0 already, from the same state
  if (measured) p = t.last_probe() ? *t.last_probe() : measure_jacobian(borrowed(model), cfg, t.snapshot(), cancel);
  if (cancel) {
    while (t.step())
      if (cancel->load(std::memory_order_relaxed)) throw Cancelled{};
  }
  TrialResult r = t.finish();
  if (measured) r.probe_start = p;
  return r;
}

control::ControllerParams probe_hold_gains() {
  // 2000 N/m against the trials' 60: each 1 mm probe move (and the settling before a
  // trial) is done in a fraction of a second. What the tissue does for a given W does
  // not depend on how W got there, but for friction.
  control::ControllerParams hold;
  hold.kp = 2000.0;
  hold.ki = 4000.0;
  hold.kd = 150.0;
  return hold;
}

Probe measure_jacobian(const WorldModel& model, const TrialConfig& cfg, const Snapshot& at) {
  return measure_jacobian(borrowed(model), cfg, at);
}

Probe measure_jacobian(const std::shared_ptr<const WorldModel>& model_ptr, const TrialConfig& cfg,
                       const Snapshot& at, const std::atomic<bool>* cancel) {
  const WorldModel& model = *model_ptr;
  const control::ControllerParams hold = probe_hold_gains();
  constexpr double h = 1e-3;        // m
  const double hold_time = model.scene.probe_hold;  // s
  robot::Frames fr;
  robot::forward(model.kin, at.q, fr);
  const Vec3 W0 = fr.wrist();
  Mat3 dW, dT;
  Vec3 Tc = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    Vec3 Wp[2], Tp[2];
    for (int side = 0; side < 2; ++side) {
      const Vec3 target = W0 + (side == 0 ? h : -h) * Vec3::Unit(k);
      Trial t(model_ptr, cfg, at, target, hold);
      const auto n = std::llround(hold_time / model.scene.dt);
      for (std::int64_t i = 0; i < n && !t.done(); ++i) {
        t.step();
        if (cancel && cancel->load(std::memory_order_relaxed)) throw Cancelled{};
      }
      Wp[side] = t.wrist();
      Tp[side] = t.tip();
    }
    dW.col(k) = Wp[0] - Wp[1];
    dT.col(k) = Tp[0] - Tp[1];
    Tc += 0.5 * (Tp[0] + Tp[1]) / 3.0;
  }
  Probe p;
  p.J = dT * dW.inverse();
  p.W = W0;
  // the tip at W0 itself, from the symmetric pairs
  p.T = Tc;
  // the point of the shaft that moves least laterally when W moves across it:
  // delta(s) = dW + (s / L) (dT - dW) for the two lateral unit moves
  const Vec3 u = (p.T - W0).normalized();
  const double L = (p.T - W0).norm();
  double num = 0.0, den = 0.0;
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = Vec3::Unit(k);
    const Vec3 a = e - u.dot(e) * u;
    const Vec3 dd = p.J * e - e;
    const Vec3 b = dd - u.dot(dd) * u;
    num += a.dot(b);
    den += b.dot(b);
  }
  const double s = den > 0.0 ? -num / den * L : 0.0;
  p.pivot = W0 + s * u;
  return p;
}

}  // namespace keyhole::sim
