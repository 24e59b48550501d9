#include "sim/trial.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "control/laws.hpp"
#include "sim/stages.hpp"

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
// smooth 0 -> 1 over [0, 1] (zero velocity at both ends)
double ramp(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}
// a non-owning handle for the synchronous calls whose caller keeps the model alive
std::shared_ptr<const WorldModel> borrowed(const WorldModel& m) {
  return std::shared_ptr<const WorldModel>(std::shared_ptr<const WorldModel>(), &m);
}
}  // namespace

void Trial::build(const robot::Joints& q) {
  const WorldModel& m = *model_ptr_;
  const Scene& sc = m.scene;
  robot::ApolloOptions opt;
  opt.wrist_held = m.wrist_held;
  opt.dt = d_.clock.dt;
  d_.arm.sim = std::make_unique<robot::ApolloSim>(m.kin, sc.robot, sc.instrument, q, opt);
  d_.tissue.state = orifice::initial_state(m.orifice);
  d_.arm.tau_motor.setZero();
  d_.arm.tau_orifice.setZero();
  orifice::start(m.orifice, d_.tissue.state, m.W0, m.T0);
}

// the stages before the clock ticks
void Trial::advance() {
  const WorldModel& m = *model_ptr_;
  stage::estimate(m, d_);
  stage::control(m, d_);
  stage::actuate(m, d_);
  stage::orifice(m, d_);
  stage::integrate(m, d_);
}

// one step of a settling hold: no estimate (the hold's law has none), no target
void Trial::hold_step() {
  const WorldModel& m = *model_ptr_;
  stage::control(m, d_);
  stage::actuate(m, d_);
  stage::orifice(m, d_);
  stage::integrate(m, d_);
  stage::sense(m, d_);
  stage::measure(m, d_);
}

// the stages at the new instant; false when its state cannot be used
bool Trial::sense_now() {
  const WorldModel& m = *model_ptr_;
  const bool valid = stage::sense(m, d_);
  if (valid) {
    stage::measure(m, d_);
    stage::target(m, d_);
  }
  return valid;
}

Trial::Trial(std::shared_ptr<const WorldModel> model_ptr, TrialConfig cfg_in, const LogPolicy& log,
             std::optional<std::uint64_t> seed)
    : model_ptr_(std::move(model_ptr)) {
  const WorldModel& model = *model_ptr_;
  const Scene& sc = model.scene;
  d_.cfg = std::move(cfg_in);
  d_.seed = seed.value_or(sc.seed);
  d_.clock.mode = Mode::locked;
  d_.clock.dt = sc.dt;
  obs_.policy = log;
  d_.result.limited = sc.robot.limited();
  const TrialConfig& cfg = d_.cfg;
  // the encoders read from the first kinematics on (settling included)
  if (sc.sensors.encoders.enabled) d_.sensed.encoders = sensor::Reader(sc.sensors.encoders, sc.dt, {});
  build(model.q0);
  control::ControllerParams& params = d_.control.params;
  params = control::make_params(cfg.controller, d_.clock.dt);
  // an image in the probe's frame gives the error alone: dynamic Broyden must fit the
  // target's motion itself
  d_.sensed.probe_image = sensor::probe_image(sc.sensors);
  d_.sensed.fov = sensor::field_of_view(sc.sensors);
  params.estimator.drift = d_.sensed.probe_image;
  // Start from the locked mode's steady state: the integral already balances what
  // gravity compensation misses (the held wrist's moment, a scaled model), so t = 0
  // is an equilibrium and the transient is the adjust move alone. With a physical
  // orifice the tissue's share is found by settling.
  Vec3 integral0 = Vec3::Zero();
  if (params.ki > 0.0 && model.wrist_held) {
    const robot::Joints hold = robot::gravity_torque_full(model.kin, model.frames0);
    const Vec3 residual = hold.head<3>() - robot::gravity_compensation(model.kin, model.frames0);
    integral0 = control::guarded_solve(Mat3(params.ki * model.J_r0.transpose()), residual).x;
  }
  d_.control.state = control::init_controller(params, cfg.controller.J_hat0, model.W0, model.T0,
                                              Vec3::Zero(), integral0);
  // the torque held before the move: the locked steady state
  d_.arm.tau3 = robot::gravity_compensation(model.kin, model.frames0) +
                model.J_r0.transpose() * (params.ki * integral0);

  d_.clock.settling = true;
  stage::sense(model, d_);
  stage::measure(model, d_);
  if (!d_.clock.done && (sc.settle > 0.0 || cfg.start_offset.squaredNorm() > 0.0)) {
    if (model.orifice.has_nodes()) settle_to_rest(sc.settle, cfg.start_offset);
    else settle(sc.settle, cfg.start_offset);
  }
  d_.clock.settling = false;
  start_clock();
}

Trial::Trial(std::shared_ptr<const WorldModel> model_ptr, TrialConfig cfg_in, const Snapshot& from,
             const Vec3& W_hold, const control::ControllerParams& gains)
    : model_ptr_(std::move(model_ptr)) {
  const WorldModel& model = *model_ptr_;
  d_.cfg = std::move(cfg_in);
  d_.seed = model.scene.seed;
  d_.clock.mode = Mode::locked;
  d_.clock.dt = model.scene.dt;
  build(from.q);
  d_.arm.sim->set_state(from.q, from.qd);
  d_.tissue.state = from.tissue;
  // a hold measures the plant about the model's start pose, as the build placed it
  // (the jacobian plant is linear: its reference moves no J, only the last bits)
  orifice::start(model.orifice, d_.tissue.state, model.W0, model.T0);
  control::ControllerParams& params = d_.control.params;
  params = gains;
  params.dt = d_.clock.dt;
  params.type = ControllerType::tip;
  const Vec3 integral = params.ki > 0.0 ? Vec3(from.f_integral / params.ki) : Vec3::Zero();
  d_.control.state = control::init_controller(params, Mat3::Identity(), W_hold, Vec3::Zero(), Vec3::Zero(), integral);
  d_.control.state.W_d = W_hold;
  d_.arm.tau3.setZero();
  d_.clock.settling = true;  // no metrics, no divergence: this is a measurement hold
  stage::sense(model, d_);
  stage::measure(model, d_);
  d_.clock.steps = std::numeric_limits<std::int64_t>::max();
}

Trial::~Trial() = default;

// Switches to the stiff hold of settling (the probe measurement's gains), keeping the
// integral force ki * int(eps) across the change of ki; returns the trial's gains.
control::ControllerParams Trial::enter_hold() {
  control::ControllerParams& params = d_.control.params;
  const control::ControllerParams trial_params = params;
  params = probe_hold_gains();
  params.dt = d_.clock.dt;
  params.type = ControllerType::tip;
  d_.control.state.integral *= trial_params.ki > 0.0 ? trial_params.ki / params.ki : 0.0;
  return trial_params;
}

void Trial::settle(double duration, const Vec3& offset) {
  // Positioning before the trial, as the urologist does before locking: W is held
  // stiffly (the probe measurement's gains) and moved smoothly to W0 + offset over
  // the first half, so the arm, the wrist and the tissue come to rest there. The
  // trial's PI then takes over with the same integral force.
  const WorldModel& m = *model_ptr_;
  const control::ControllerParams trial_params = enter_hold();
  control::ControllerState& c = d_.control.state;
  const double dt = d_.clock.dt;
  const Vec3 W_start = m.W0;
  const std::int64_t n = std::max<std::int64_t>(1, std::llround(duration / dt));
  for (std::int64_t i = 1; i <= n && !d_.clock.done; ++i) {
    c.W_d = W_start + ramp(2.0 * static_cast<double>(i) / static_cast<double>(n)) * offset;
    hold_step();
  }
  c.W_d = W_start + offset;
  c.integral *= trial_params.ki > 0.0 ? d_.control.params.ki / trial_params.ki : 0.0;
  d_.control.params = trial_params;
  d_.result.settle_time = static_cast<double>(n) * dt;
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
  const WorldModel& m = *model_ptr_;
  const control::ControllerParams trial_params = enter_hold();
  control::ControllerState& c = d_.control.state;
  const double dt = d_.clock.dt;
  const SettleConfig& rest = m.scene.settle_rest;
  const Vec3 W_start = m.W0;
  const std::int64_t cap_n = std::max<std::int64_t>(1, std::llround(cap / dt));
  const std::int64_t ramp_n = std::max<std::int64_t>(1, std::llround(std::min(1.0, 0.5 * cap) / dt));
  const std::int64_t cycle_n = std::max<std::int64_t>(1, std::llround(0.1 / dt));
  const int quiet_needed = std::max(1, static_cast<int>(std::ceil(rest.hold / (cycle_n * dt) - 1e-9)));
  orifice::relax(m.orifice, d_.tissue.state, d_.tissue.shaft);
  std::int64_t i = 0;
  int quiet = 0;
  Vec3 T_cycle = d_.arm.T;
  while (i < cap_n && !d_.clock.done) {
    ++i;
    c.W_d = W_start + ramp(static_cast<double>(i) / static_cast<double>(ramp_n)) * offset;
    hold_step();
    if (i >= ramp_n && (i - ramp_n) % cycle_n == 0) {
      const double speed = (d_.arm.T - T_cycle).norm() / (static_cast<double>(cycle_n) * dt);
      const bool still = i > ramp_n && speed < rest.tip_speed && d_.tissue.load.node_rate < rest.network_rate;
      quiet = still ? quiet + 1 : 0;
      T_cycle = d_.arm.T;
      if (quiet >= quiet_needed) break;
      orifice::relax(m.orifice, d_.tissue.state, d_.tissue.shaft);
    }
  }
  d_.result.settle_time = static_cast<double>(i) * dt;
  // hand the whole held force to the trial's PI (its integral), so t = 0 starts from
  // the force balance the hold reached
  const control::ControllerParams& hold = d_.control.params;
  const Vec3 held = hold.ki * c.integral + hold.kp * (c.W_d - d_.sensed.W_m);
  c.integral = trial_params.ki > 0.0 ? Vec3(held / trial_params.ki) : Vec3::Zero();
  c.W_d = d_.sensed.W_m;
  d_.control.params = trial_params;
}

void Trial::start_clock() {
  const WorldModel& m = *model_ptr_;
  const Scene& sc = m.scene;
  const TrialConfig& cfg = d_.cfg;
  const double dt = d_.clock.dt;
  d_.clock.k = 0;
  d_.clock.mode = cfg.mode;
  // t = 0 is wherever settling left the arm: the plant and the targets start there
  orifice::start(m.orifice, d_.tissue.state, d_.arm.W, d_.arm.T);
  control::ControllerParams p = d_.control.params;
  if (cfg.mode != Mode::adjust) p.type = ControllerType::tip;  // W_d = W0
  const Vec3 integral = d_.control.state.integral;
  d_.control.state = control::init_controller(p, cfg.controller.J_hat0, d_.arm.W, d_.arm.T, commanded(cfg), integral);
  d_.result.measured = logs_measurements(sc);
  TargetData& g = d_.target;
  SensedData& s = d_.sensed;
  g.motion = target::TargetMotion(cfg.target);
  g.center = d_.control.state.T_d;
  g.tracked = cfg.mode == Mode::adjust && (g.motion.moves() || sc.sensors.target.enabled);
  // a tissue target is tied to the network as it lies at t = 0
  const target::Kind& motion = target::kind_of(cfg.target.type);
  if (motion.follows_tissue())
    g.tissue_point = motion.tie(cfg.target, m.orifice, orifice::nodes(m.orifice, d_.tissue.state), g.center);
  g.truth = g.center + stage::target_offset(m, d_);
  g.velocity = g.motion.velocity(0.0);
  if (g.tracked) {
    if (sc.sensors.target.enabled) {
      s.target = sensor::Reader(sc.sensors.target, dt, {d_.seed, sensor::noise_trial_id(cfg), sensor::kStreamTarget});
      s.target.start(0, s.probe_image ? stage::image_truth(d_) : g.truth);
      s.in_view = s.target.seen();
      s.W_hold = s.W_m;
      if (s.fov.shape != sensor::FovShape::none) d_.result.time_out_of_view = 0.0;
    }
    g.held = sc.sensors.target.enabled ? s.target.held() : g.truth;
  }
  if (sc.sensors.tip.enabled) {
    s.tip = sensor::Reader(sc.sensors.tip, dt, {d_.seed, sensor::noise_trial_id(cfg), sensor::kStreamTip});
    s.tip.start(0, d_.arm.T);
  }
  stage::measure(m, d_);
  stage::target(m, d_);
  d_.clock.steps = std::llround(sc.duration / dt);
  d_.clock.divergence = sc.metrics.divergence.value_or(std::max(0.05, 5.0 * commanded(cfg).norm()));

  d_.result.name = cfg.name;
  d_.result.campaign = cfg.campaign;
  d_.result.controller = cfg.controller.type;
  d_.result.mode = cfg.mode;
  d_.result.orifice = sc.orifice.type;
  start_observers(m, d_, obs_);
  observe_start(model_ptr_, d_, obs_);
}

bool Trial::needs_command() const {
  return d_.clock.mode == Mode::adjust && !d_.clock.settling && !control::law(d_.control.params.type).adjust;
}

void Trial::set_command(const ExternalCommand& c) {
  if (c.f_W && c.W_d) throw std::invalid_argument("give f_W or W_d, not both");
  if (c.f_W && !c.f_W->allFinite()) throw std::invalid_argument("f_W is not finite");
  if (c.W_d && !c.W_d->allFinite()) throw std::invalid_argument("W_d is not finite");
  if (c.J_hat && !c.J_hat->allFinite()) throw std::invalid_argument("J_hat is not finite");
  d_.control.pending = c;
}

void Trial::set_mode(Mode mode) {
  control::ControllerState& c = d_.control.state;
  if (mode == Mode::locked) c.W_d = d_.arm.W;
  if (mode != Mode::adjust) c.T_d = d_.arm.T;
  d_.clock.mode = mode;
}

void Trial::command(const Vec3& delta_T) {
  control::ControllerState& c = d_.control.state;
  c.T_d = d_.arm.T + delta_T;
  d_.target.center = c.T_d;
  d_.clock.divergence = std::max(d_.clock.divergence, 5.0 * delta_T.norm());
  // eq. 5 from here for the wrist law; the tip laws only need T_d
  c.W_d = d_.arm.W + control::guarded_solve(c.est.J_hat, delta_T).x;
  d_.clock.mode = Mode::adjust;
}

void Trial::push(const Vec3& F) { d_.arm.hand = F; }

void Trial::unlimited() { d_.clock.steps = std::numeric_limits<std::int64_t>::max(); }

bool Trial::step() {
  ClockData& clk = d_.clock;
  auto& pending = d_.control.pending;
  if (clk.done) {
    pending.reset();
    return false;
  }
  if (clk.k >= clk.steps) {
    clk.done = true;
    pending.reset();
    return false;
  }
  if (needs_command() && !(pending && (pending->f_W || pending->W_d)))
    throw std::logic_error("controller.type external: the step needs a command (a force f_W or a wrist target W_d)");
  advance();
  ++clk.k;
  const bool valid = sense_now();
  observe_step(model_ptr_, d_, obs_, valid);
  if (clk.k >= clk.steps) clk.done = true;
  pending.reset();
  return !clk.done;
}

Capture Trial::capture_now() const { return sim::capture_now(*model_ptr_, d_); }

Snapshot Trial::snapshot() const { return sim::snapshot(d_); }

void Trial::check_joint_state(const robot::Joints& q, const robot::Joints& qd) const {
  if (d_.clock.done) throw std::logic_error("the trial has ended: its state can no longer be set");
  if (!q.allFinite()) throw std::invalid_argument("q: not finite");
  if (!qd.allFinite()) throw std::invalid_argument("qdot: not finite");
  const WorldModel& m = *model_ptr_;
  const RobotConfig& rb = m.scene.robot;
  const int free = m.wrist_held ? 3 : 6;
  for (int i = 0; i < free; ++i) {
    if (!(q[i] > rb.q_min[i] && q[i] < rb.q_max[i]))
      throw std::invalid_argument("q[" + std::to_string(i) + "]: " + std::to_string(q[i]) +
                                  " rad is not inside joint " + std::to_string(i + 1) + "'s limits (" +
                                  std::to_string(rb.q_min[i]) + ", " + std::to_string(rb.q_max[i]) + ")");
  }
  // the jacobian plant holds the passive joints where they are
  for (int i = free; i < 6; ++i) {
    if (q[i] != d_.arm.q[i] || qd[i] != 0.0)
      throw std::invalid_argument("q[" + std::to_string(i) + "], qdot[" + std::to_string(i) + "]: joint " +
                                  std::to_string(i + 1) +
                                  " is held by the scene's orifice (the jacobian plant): keep its q, qdot 0");
  }
}

// the kinematics and the encoders follow at once (measure_encoders() also sets T_m
// from them: a tracker's next reading comes with the next step)
void Trial::place_joints(const robot::Joints& q, const robot::Joints& qd) {
  const WorldModel& m = *model_ptr_;
  d_.arm.sim->set_state(q, qd);
  d_.arm.sim->read(d_.arm.q, d_.arm.qd);
  stage::kinematics(m, d_);
  stage::measure_encoders(m, d_);
}

void Trial::set_state(const robot::Joints& q, const robot::Joints& qd) {
  check_joint_state(q, qd);
  place_joints(q, qd);
}

void Trial::restore(const Snapshot& s) {
  check_joint_state(s.q, s.qd);
  const WorldModel& model = *model_ptr_;
  const orifice::OrificeState& t = s.tissue;
  if (!orifice::fits(model.orifice, t))
    throw std::invalid_argument("snapshot: its tissue is not this model's (" +
                                std::to_string(orifice::nodes(model.orifice, t).size()) + " nodes, this one has " +
                                std::to_string(orifice::rest_nodes(model.orifice).size()) + ")");
  if (!s.f_integral.allFinite() || !s.integral.allFinite())
    throw std::invalid_argument("snapshot: its integral is not finite");
  d_.tissue.state = t;
  const double ki = d_.control.params.ki;
  d_.control.state.integral = s.ki == ki ? s.integral : ki > 0.0 ? Vec3(s.f_integral / ki) : Vec3::Zero();
  place_joints(s.q, s.qd);
}

double Trial::energy() const {
  const WorldModel& m = *model_ptr_;
  const auto& kin = m.kin;
  const robot::Frames& f = d_.arm.frames;
  double v = 0.0;
  for (int k = 0; k < 6; ++k) v -= kin.links[k].mass * kin.gravity.dot(f.f[k + 1] * kin.links[k].com);
  v -= kin.instrument_mass * kin.gravity.dot(f.f[6] * kin.instrument_com);
  return v + d_.arm.sim->kinetic_energy() + orifice::energy(m.orifice, d_.tissue.state, d_.tissue.shaft);
}

TrialResult Trial::finish() {
  while (step()) {
  }
  complete(*model_ptr_, d_, obs_, d_.result, obs_.unkept);
  obs_.unkept.reset();
  return std::move(d_.result);
}

TrialResult Trial::result() const {
  TrialResult r = d_.result;
  complete(*model_ptr_, d_, obs_, r, obs_.unkept);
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
