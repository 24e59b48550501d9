#include "sim/observers.hpp"

#include <algorithm>
#include <cmath>

#include "control/laws.hpp"
#include "sim/stages.hpp"
#include "sim/trial.hpp"

namespace keyhole::sim {

namespace {

void log_row(const WorldModel& m, TrialData& d, Observers& o) {
  const ClockData& c = d.clock;
  if (c.k % o.log_every != 0 && !c.done && c.k != c.steps) return;
  const ArmData& a = d.arm;
  const SensedData& sn = d.sensed;
  const ControlData& ct = d.control;
  Sample s;
  s.t = d.time();
  s.W = a.W;
  // the W the PI is pulling towards: W_d of the wrist law and the locked mode,
  // W + J_hat^-1 (T_d - T) for the tip laws
  if (c.mode == Mode::free) {
    s.W_d = a.W;
  } else if (c.mode == Mode::locked || ct.params.type == ControllerType::wrist) {
    s.W_d = ct.state.W_d;
  } else if (sn.probe_image && !sn.in_view) {
    s.W_d = sn.W_hold;  // the hold while the target is out of view
  } else if (!control::law(ct.params.type).adjust) {
    // an external command: its W target, or none (W itself) under a force
    s.W_d = ct.pending && ct.pending->f_W ? sn.W_m : ct.state.W_d;
  } else {
    s.W_d = sn.W_m + control::guarded_solve(ct.state.est.J_hat, ct.state.T_d - sn.T_m).x;
  }
  s.W_m = sn.W_m;
  s.T_m = sn.T_m;
  s.X = d.target.tracked ? d.target.truth : ct.state.T_d;
  s.T = a.T;
  s.T_d = ct.state.T_d;
  s.e = (ct.state.T_d - a.T).norm();
  s.J_hat = ct.state.est.J_hat;
  s.tau = a.tau3;
  s.F = d.tissue.load.F;
  s.q = a.q;
  const Vec3 axis = m.scene.orifice.axis.normalized();
  const Vec3 err = ct.state.T_d - a.T;
  s.e_axial = err.dot(axis);
  s.e_lateral = (err - s.e_axial * axis).norm();
  if (o.probe) s.J_p = o.probe->J;
  // Nothing non-finite is written: the first such sample ends the trial instead.
  if (!(std::isfinite(s.e) && s.W_d.allFinite() && s.J_hat.allFinite() && s.tau.allFinite() &&
        s.F.allFinite() && s.J_p.allFinite())) {
    stage::stop(d, "a logged value is not finite (W_d, J_hat, tau, F or the probed J overflowed)");
    return;
  }
  if (o.policy.sink) o.policy.sink->write(s);
  auto& kept = d.result.log;
  if (o.policy.recent && o.policy.max_kept > 0) {
    if (kept.size() >= 2 * o.policy.max_kept)
      kept.erase(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(o.policy.max_kept));
    kept.push_back(s);
  } else if (o.rows % o.keep_every == 0) {
    kept.push_back(s);
    o.unkept.reset();
  } else {
    o.unkept = s;
  }
  ++o.rows;
}

void capture(const WorldModel& m, TrialData& d, Observers& o) {
  const std::int64_t k = d.clock.k;
  while (o.next_capture < o.capture_steps.size() && o.capture_steps[o.next_capture] <= k) {
    if (o.capture_steps[o.next_capture] == k) d.result.captures.push_back(capture_now(m, d));
    ++o.next_capture;
  }
}

void probe_now(const std::shared_ptr<const WorldModel>& m, const TrialData& d, Observers& o) {
  // the holds run on their own Trials built from a snapshot: nothing of this one moves
  o.probe = measure_jacobian(m, d.cfg, snapshot(d));
  o.probe_t = d.time();
}

// the instant's errors: the metrics judge the tip against the true target
void add_errors(const TrialData& d, Observers& o) {
  const TargetData& g = d.target;
  if (g.tracked) o.tracking.add(d.time(), g.truth - d.arm.T, g.velocity);
  o.metrics.add(d.time(), d.arm.T, g.tracked ? g.truth : d.control.state.T_d);
}

}  // namespace

void start_observers(const WorldModel& m, TrialData& d, Observers& o) {
  const Scene& sc = m.scene;
  const double dt = d.clock.dt;
  if (d.target.tracked) o.tracking = TrackingAccumulator(sc.metrics.tolerance, sc.duration);
  o.metrics = MetricsAccumulator(sc.metrics.tolerance, d.arm.T, commanded(d.cfg));
  o.log_every = std::max<std::int64_t>(1, std::llround(sc.log_dt / dt));
  if (sc.probe_dt > 0.0) o.probe_every = std::max<std::int64_t>(1, std::llround(sc.probe_dt / dt));
  d.result.probed = o.probe_every > 0;
  const std::int64_t rows = d.clock.steps / o.log_every + 2;
  if (o.policy.max_kept > 0 && !o.policy.recent) {
    const auto cap = static_cast<std::int64_t>(o.policy.max_kept);
    o.keep_every = std::max<std::int64_t>(1, (rows + cap - 1) / cap);
  }
  if (o.policy.max_kept == 0 || !o.policy.recent)
    d.result.log.reserve(static_cast<std::size_t>(rows / o.keep_every + 2));
  if (sc.render.enabled) {
    for (double t : sc.render.times) o.capture_steps.push_back(std::llround(t / dt));
    for (double t : video_frame_times(sc)) o.capture_steps.push_back(std::llround(t / dt));
    std::sort(o.capture_steps.begin(), o.capture_steps.end());
    // a snapshot and a frame (or slow-motion frames) on one step: one capture
    o.capture_steps.erase(std::unique(o.capture_steps.begin(), o.capture_steps.end()), o.capture_steps.end());
  }
}

void observe_start(const std::shared_ptr<const WorldModel>& m, TrialData& d, Observers& o) {
  if (d.clock.done) return;
  add_errors(d, o);
  if (o.probe_every) probe_now(m, d, o);
  log_row(*m, d, o);
  capture(*m, d, o);
}

void observe_step(const std::shared_ptr<const WorldModel>& mp, TrialData& d, Observers& o, bool valid) {
  if (d.clock.settling) return;
  const WorldModel& m = *mp;
  const orifice::Load& load = d.tissue.load;
  TrialResult& r = d.result;
  if (valid) add_errors(d, o);
  r.max_orifice_force = std::max(r.max_orifice_force, load.F.norm());
  r.peak_contact_pressure = std::max(r.peak_contact_pressure, load.peak_pressure);
  r.peak_strain = std::max(r.peak_strain, load.peak_strain);
  if (load.F.norm() > m.scene.metrics.force_limit) r.time_over_force_limit += d.clock.dt;
  // the true target outside the field of view at the step's end (what the image
  // would see without latency): the step counts
  // (counted in steps, so that 6.22 s reads 6.22, not a sum of 6220 roundings)
  if (valid && r.time_out_of_view && !sensor::in_view(d.sensed.fov, stage::image_truth(d)))
    *r.time_out_of_view = static_cast<double>(++o.out_of_view_steps) * d.clock.dt;
  if (!valid) return;
  // the last sample is probed too, so the final J_hat has a J to compare with
  const ClockData& c = d.clock;
  if (o.probe_every && (c.k % o.probe_every == 0 || c.k >= c.steps || c.done)) probe_now(mp, d, o);
  log_row(m, d, o);
  capture(m, d, o);
}

Capture capture_now(const WorldModel& m, const TrialData& d) {
  Capture c;
  c.t = d.time();
  c.q = d.arm.q;
  const std::span<const Vec3> nodes = orifice::nodes(m.orifice, d.tissue.state);
  c.nodes.assign(nodes.begin(), nodes.end());
  c.W = d.arm.W;
  c.T = d.arm.T;
  c.T_d = d.control.state.T_d;
  c.F = d.tissue.load.F;
  return c;
}

Snapshot snapshot(const TrialData& d) {
  Snapshot s;
  s.q = d.arm.q;
  s.qd = d.arm.qd;
  s.tissue = d.tissue.state;
  s.f_integral = d.control.params.ki * d.control.state.integral;
  s.integral = d.control.state.integral;
  s.ki = d.control.params.ki;
  return s;
}

void complete(const WorldModel& m, const TrialData& d, const Observers& o, TrialResult& r,
              const std::optional<Sample>& unkept) {
  if (d.target.tracked) r.tracking = o.tracking.result();
  if (unkept) r.log.push_back(*unkept);  // the last row is always kept
  r.end_time = r.log.empty() ? 0.0 : r.log.back().t;
  r.metrics = o.metrics.result();
  r.final_J_hat = d.control.state.est.J_hat;
  r.J_hat_updates = d.control.state.est.updates;
  if (o.probe_every && o.probe) {
    r.probe_final = o.probe;
    r.probe_final_t = o.probe_t;
  }
  if (r.status != Status::diverged) {
    const bool ok =
        r.metrics.convergence_time.has_value() && r.metrics.final_error <= m.scene.metrics.tolerance;
    r.status = ok ? Status::converged : Status::not_converged;
  } else {
    r.metrics.convergence_time.reset();
    for (auto& c : r.metrics.convergence_at) c.reset();
  }
}

}  // namespace keyhole::sim
