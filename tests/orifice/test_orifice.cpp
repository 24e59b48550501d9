// The physical orifices against theory (the lever model), the paper's claims (a
// moving pivot in the foam, > 20 mm of insertion-point motion in the rectum, lower
// forces with a passive wrist) and physics (no energy from nowhere).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "io/scene_file.hpp"
#include "orifice/orifice.hpp"
#include "io/outputs.hpp"
#include "sim/paper_util.hpp"
#include "sim/stats.hpp"
#include "orifice/network.hpp"

namespace keyhole::testing {
namespace {

// the network kind's own model and state (orifice/network.hpp)
[[maybe_unused]] const orifice::NetworkModel& net(const orifice::OrificeModel& m) { return orifice::network_of(m); }
[[maybe_unused]] orifice::NetworkState& net(orifice::OrificeState& s) { return orifice::network_of(s); }
[[maybe_unused]] const orifice::NetworkState& net(const orifice::OrificeState& s) { return orifice::network_of(s); }


constexpr double kMm = 1e-3;

// distance from point A to the line through W and T
double line_distance(const Vec3& A, const Vec3& W, const Vec3& T) {
  const Vec3 u = (T - W).normalized();
  const Vec3 d = A - W;
  return (d - u.dot(d) * u).norm();
}

sim::Probe probe_at(const std::shared_ptr<const sim::WorldModel>& m, const Vec3& offset) {
  TrialConfig t;
  t.name = "probe";
  t.mode = Mode::locked;
  t.controller = m->scene.controller;
  t.start_offset = offset;
  sim::Trial trial(m, t);
  return sim::measure_jacobian(m, t, trial.snapshot());
}

TEST(Fulcrum, MeasuredJacobianIsTheLeverModel) {
  const Scene s = load_scene(scene_path("scenes/orifices/fulcrum.yaml"));
  const auto m = sim::make_model(s);
  const sim::Probe p = probe_at(m, Vec3::Zero());
  const double d = (p.T - s.orifice.point).norm(), L = (p.T - p.W).norm();
  const double lever = -d / (L - d);
  EXPECT_NEAR(p.J(0, 0), lever, 0.05 * std::abs(lever));
  EXPECT_NEAR(p.J(2, 2), lever, 0.05 * std::abs(lever));
  EXPECT_NEAR(p.J(1, 1), 1.0, 0.05);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (i != j) {
        EXPECT_LT(std::abs(p.J(i, j)), 0.05) << i << j;
      }
  // the instantaneous centre of rotation is A
  EXPECT_LT((p.pivot - s.orifice.point).norm(), 1 * kMm);
}

TEST(Fulcrum, ShaftStaysOnTheFulcrumDuringEveryMove) {
  const Scene s = load_scene(scene_path("scenes/orifices/fulcrum.yaml"));
  const auto rs = sim::run_scene(sim::build_model(s), 2);
  double worst = 0.0, largest_move = 0.0;
  for (const auto& r : rs) {
    for (const auto& smp : r.log) {
      worst = std::max(worst, line_distance(s.orifice.point, smp.W, smp.T));
      largest_move = std::max(largest_move, (smp.W - r.log.front().W).norm());
    }
    EXPECT_NE(r.status, sim::Status::diverged) << r.name;
  }
  EXPECT_GT(largest_move, 15 * kMm);  // the wrist really moved across
  EXPECT_LT(worst, 0.5 * kMm);
}

TEST(Foam, PivotMovesWithTheLoadWithinTheBand) {
  // the campaign's poses: where its trials start and where their 20 mm moves end
  // (the load on the foam changes with the probe's tilt and the wrist's push)
  const Scene s = load_scene(scene_path("scenes/paper/experiment.yaml"),
                             {"time.duration=25", "campaign.trials_per_controller=4",
                              "campaign.controllers=[tip]"});
  const auto m = sim::make_model(s);
  double lo = 1e9, hi = -1e9;
  const Vec3 a = s.orifice.axis;
  for (const auto& t : s.trials) {
    sim::Trial trial(m, t);
    const sim::Probe start = sim::measure_jacobian(m, t, trial.snapshot());
    trial.finish();
    const sim::Probe end = sim::measure_jacobian(m, t, trial.snapshot());
    for (const auto* p : {&start, &end}) {
      const double along = (p->pivot - s.orifice.point).dot(a);
      lo = std::min(lo, along);
      hi = std::max(hi, along);
    }
  }
  const double band = orifice::record_number(s.orifice, 0, "length");  // 20 mm
  std::printf("foam pivot along the channel: %.2f .. %.2f mm (band 0 .. %.0f mm)\n", lo * 1e3,
              hi * 1e3, band * 1e3);
  // With the wall-to-middle blocks' shear stiffness (G = E / 3) the wall can no longer
  // slide sideways for free, and the pivot moves ~2 mm instead of the ~17 mm of a
  // shear-free network (docs/orifices.md): it still moves with the load.
  EXPECT_GE(hi - lo, 1 * kMm);
  EXPECT_GE(lo, 0.0);   // inside the band: the foam, not the shaft's ends, carries it
  EXPECT_LE(hi, band);
}

TEST(Rectal, InsertionPointMovesAndJIsFullAndPoseDependent) {
  const Scene s = load_scene(scene_path("scenes/orifices/rectal.yaml"));
  const auto m = sim::make_model(s);
  // a sweep of the biopsy workspace: the wrist 20 mm across and along the channel
  const Vec3 sweep[] = {Vec3(0, 0, 0),       Vec3(0.02, 0, 0),  Vec3(-0.02, 0, 0),
                        Vec3(0, 0, 0.02),    Vec3(0, 0, -0.02), Vec3(0, 0.02, 0),
                        Vec3(0, -0.02, 0)};
  std::vector<sim::Probe> ps;
  for (const Vec3& o : sweep) ps.push_back(probe_at(m, o));
  double lo = 1e9, hi = -1e9, off_diag = 0.0, change = 0.0;
  for (const auto& p : ps) {
    const double along = (p.pivot - s.orifice.point).dot(s.orifice.axis);
    lo = std::min(lo, along);
    hi = std::max(hi, along);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (i != j) off_diag = std::max(off_diag, std::abs(p.J(i, j)));
    change = std::max(change, (p.J - ps[0].J).cwiseAbs().maxCoeff());
  }
  double jxx_lo = 1e9, jxx_hi = -1e9;
  for (const auto& p : ps) {
    jxx_lo = std::min(jxx_lo, p.J(0, 0));
    jxx_hi = std::max(jxx_hi, p.J(0, 0));
  }
  std::printf("rectal: insertion point moves %.1f mm (%.3f .. %.3f m along the channel), J_xx %.3f .. %.3f, "
              "largest off-diagonal %.3f, largest change from the centre %.3f\n",
              (hi - lo) * 1e3, lo, hi, jxx_lo, jxx_hi, off_diag, change);
  EXPECT_GT(hi - lo, 20 * kMm) << "insertion point range " << lo << " .. " << hi;
  EXPECT_GE(off_diag, 0.05);
  EXPECT_GE(change, 0.05);
}

// total energy with the actuators off: gravity pulls the arm through the tissue;
// joint and tissue damping and friction may only take energy out. The bound is the
// drift of the arm's own integrator, measured the same way with the tissue out of
// reach (a fulcrum of zero stiffness, a network 1 m away).
struct EnergyRun {
  double e0 = 0.0, lowest = 0.0, worst_rise = 0.0;
  int steps = 0;
  double t_end = 0.0;
};

EnergyRun run_actuators_off(OrificeType type, bool tissue, bool quasi_static = false) {
  Scene s = default_scene();
  s.name = "energy";
  s.orifice = orifice::default_config(type);
  if (quasi_static && type != OrificeType::fem) orifice::set(s.orifice, "solver", 1.0);
  // the continuum at twice its shipped element size: the energy's bookkeeping does not
  // depend on it, and the test stays quick
  if (type == OrificeType::fem) orifice::set(s.orifice, "element_size", 0.005);
  if (!tissue) {
    if (type == OrificeType::fulcrum)
      for (const char* k : {"stiffness", "damping", "axial_damping"}) orifice::set(s.orifice, k, 0.0);
    else s.orifice.point += Vec3(1.0, 0.0, 0.0);
  }
  s.robot.gravity_compensation = 0.0;  // actuators off: no torque at all
  s.duration = 60.0;
  s.dt = 1e-3;
  s.settle = 0.0;
  s.metrics.divergence = 100.0;  // let it fall: no stop
  for (int i = 0; i < 6; ++i) {
    s.robot.q_min[i] = -100.0;
    s.robot.q_max[i] = 100.0;
  }
  TrialConfig t;
  t.name = "off";
  t.mode = Mode::free;
  t.controller = s.controller;
  s.trials = {t};
  const auto m = sim::make_model(s);
  sim::Trial trial(m, s.trials[0]);
  EnergyRun r;
  r.e0 = r.lowest = trial.energy();
  // the default scene starts with the probe 0.5 mm into the foam's wall: the
  // quasi-static wall, whose contacts are constraints, pushes it out in its first step
  // (the damped one stores that overlap in its contact springs from the start)
  if (quasi_static && trial.step()) {
    ++r.steps;
    r.e0 = r.lowest = trial.energy();
  }
  while (trial.step()) {
    ++r.steps;
    const double e = trial.energy();
    if (!std::isfinite(e)) {
      r.worst_rise = INFINITY;
      break;
    }
    r.worst_rise = std::max(r.worst_rise, e - r.lowest);
    r.lowest = std::min(r.lowest, e);
  }
  r.t_end = trial.time();
  return r;
}

void expect_no_energy_gain(OrificeType type, bool quasi_static = false) {
  const EnergyRun arm = run_actuators_off(type, false), with = run_actuators_off(type, true, quasi_static);
  std::printf("%s%s: energy %.3f J -> %.3f J, worst rise %.2e J; arm alone: worst rise %.2e J\n", to_string(type),
              quasi_static ? " (quasi_static)" : "",
              with.e0, with.lowest, with.worst_rise, arm.worst_rise);
  // the arm's own drift, plus 1e-12 J of round-off in summing ~100 energy terms
  EXPECT_LE(with.worst_rise, arm.worst_rise + 1e-12) << to_string(type);
  EXPECT_LT(with.lowest, with.e0 - 0.1) << "the arm should have fallen and lost energy";
  EXPECT_EQ(with.steps + 1, 60000);  // the last call ends the trial
  EXPECT_NEAR(with.t_end, 60.0, 1e-9);
}

TEST(Energy, FulcrumNeverGainsEnergy) { expect_no_energy_gain(OrificeType::fulcrum); }
TEST(Energy, FoamNeverGainsEnergy) { expect_no_energy_gain(OrificeType::foam); }
TEST(Energy, RectalNeverGainsEnergy) { expect_no_energy_gain(OrificeType::rectal); }
// the massless quasi-static wall: what the probe does to it is stored in its springs
// and arms or lost in friction and relaxation, never made
TEST(Energy, FoamQuasiStaticNeverGainsEnergy) { expect_no_energy_gain(OrificeType::foam, true); }
// the finite-element tissue: massless and quasi-static as well
TEST(Energy, FemNeverGainsEnergy) { expect_no_energy_gain(OrificeType::fem, true); }

TEST(Energy, NetworkRelaxesMonotonicallyEvenBeyondTheRelaxationTime) {
  // the implicit step has no stability limit: at 5 relaxation times a step, a shaft
  // pressed off-centre and held, the network relaxes monotonically to rest
  const orifice::OrificeModel m = orifice::build_orifice(orifice::default_config(OrificeType::foam));
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.W = m.entry - 0.2 * m.axis + Vec3(0.003, 0, 0);
  sh.u = m.axis;
  sh.length = 0.3;
  double prev = orifice::energy(m, st, sh);
  for (int k = 0; k < 2000; ++k) {
    orifice::step(m, st, sh, 5.0 * net(m).relaxation_time);
    const double e = orifice::energy(m, st, sh);
    EXPECT_LE(e, prev + 1e-12) << "step " << k;
    prev = e;
  }
}

TEST(Snapshot, ACopyOfTheTissueStateRestartsItExactly) {
  // creep arms, stick points and nodes all live in the state: a copy mid-run steps
  // bit-identically to the original
  const orifice::OrificeModel m = orifice::build_orifice(orifice::default_config(OrificeType::rectal));
  orifice::OrificeState a = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.W = m.entry - 0.2 * m.axis;
  sh.u = m.axis;
  auto at = [&](int k) {
    orifice::Shaft s = sh;
    s.W += Vec3(0.003 * std::sin(0.01 * k), 0.002 * std::sin(0.003 * k), 0.0);
    s.v_W = Vec3(0.03 * std::cos(0.01 * k), 0.006 * std::cos(0.003 * k), 0.0);
    return s;
  };
  for (int k = 0; k < 500; ++k) orifice::step(m, a, at(k), 1e-3);
  orifice::OrificeState b = a;
  for (int k = 500; k < 1000; ++k) {
    const orifice::Load la = orifice::step(m, a, at(k), 1e-3), lb = orifice::step(m, b, at(k), 1e-3);
    ASSERT_EQ(la.F, lb.F) << k;
  }
  EXPECT_EQ(net(a).x, net(b).x);
  EXPECT_EQ(net(a).q_spring, net(b).q_spring);
  EXPECT_EQ(net(a).stick, net(b).stick);
}

TEST(PassiveWrist, LowersTheOrificeForceAgainstARigidHolder) {
  // the paper's opening claim: the same move through the same foam
  const std::vector<std::string> move = {"trials=[{name: move, delta_T: [0.01, 0, 0], controller: {type: tip}}]",
                                         "render.times=[0]"};
  auto with = [&](const char* wrist) {
    std::vector<std::string> sets = move;
    sets.push_back(std::string("robot.wrist=") + wrist);
    return run_file("scenes/orifices/foam.yaml", sets)[0];
  };
  const auto passive = with("passive"), rigid = with("rigid");
  std::printf("max orifice force: passive %.3f N, rigid %.3f N (%.2fx)\n", passive.max_orifice_force,
              rigid.max_orifice_force, rigid.max_orifice_force / passive.max_orifice_force);
  // the rigid holder levers the shaft against the foam: at least twice the force (most
  // of the passive wrist's is the probe's own weight, which the foam carries either way)
  EXPECT_GT(rigid.max_orifice_force, 2.0 * passive.max_orifice_force);
  EXPECT_EQ(passive.status, sim::Status::converged);
}

TEST(Experiment, AllTrialsReachTheTargetAndAdaptationIsFaster) {
  const Scene s = load_scene(scene_path("scenes/paper/experiment.yaml"));
  const auto rs = sim::run_scene(sim::build_model(s), 2);
  ASSERT_EQ(rs.size(), 40u);
  std::vector<double> tip, adaptive;
  for (const auto& r : rs) {
    EXPECT_EQ(r.status, sim::Status::converged) << r.name;
    if (r.metrics.convergence_time)
      (r.controller == ControllerType::tip ? tip : adaptive).push_back(*r.metrics.convergence_time);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  ASSERT_EQ(tip.size(), 20u);
  ASSERT_EQ(adaptive.size(), 20u);
  const double ratio = median(tip) / median(adaptive);
  std::printf("median convergence: tip %.2f s, adaptive %.2f s, ratio %.2f\n", median(tip),
              median(adaptive), ratio);
  // the paper measured 5x; sound physics gives less here (docs/experiment.md). That
  // adaptation is faster must hold beyond the campaign's chance: the paired bootstrap's
  // lower end over the 20 starts is above 1
  // the statistics the summary reports (paired by start, the scene's seed)
  const sim::CampaignStats cs = sim::campaign_stats(s, rs);
  ASSERT_FALSE(cs.thresholds.empty());
  ASSERT_TRUE(cs.thresholds[0].tip_over_adaptive);
  const sim::MedianRatio& mr = *cs.thresholds[0].tip_over_adaptive;
  EXPECT_TRUE(mr.paired);
  ASSERT_TRUE(mr.ci && mr.ci->lo) << "no lower end";
  std::printf("paired 95 %% interval of the ratio: [%.2f, %s]\n", *mr.ci->lo,
              mr.ci->hi ? std::to_string(*mr.ci->hi).c_str() : "undetermined");
  EXPECT_GT(ratio, 1.05);
  EXPECT_GT(*mr.ci->lo, 1.0);
}

TEST(Experiment, OutputsDoNotDependOnTheThreadCount) {
  const std::vector<std::string> small = {"campaign.trials_per_controller=3", "time.duration=4"};
  const Scene s = load_scene(scene_path("scenes/paper/experiment.yaml"), small);
  const sim::WorldModel m = sim::build_model(s);
  const auto one = sim::run_scene(m, 1), two = sim::run_scene(m, 2);
  ASSERT_EQ(one.size(), 6u);
  EXPECT_EQ(io::summary_json(s, one), io::summary_json(s, two));
  for (std::size_t i = 0; i < one.size(); ++i) EXPECT_EQ(io::trial_csv(one[i]), io::trial_csv(two[i]));
}

TEST(Scenes, EveryShippedSceneValidates) {
  for (const char* f : {"scenes/paper/fig07.yaml", "scenes/paper/fig08.yaml", "scenes/paper/fig09.yaml",
                        "scenes/paper/fig11.yaml", "scenes/paper/experiment.yaml",
                        "scenes/orifices/fulcrum.yaml", "scenes/orifices/foam.yaml",
                        "scenes/orifices/rectal.yaml"}) {
    EXPECT_NO_THROW(sim::build_model(load_scene(scene_path(f)))) << f;
  }
}

}  // namespace
}  // namespace keyhole::testing

namespace keyhole::testing {
namespace {

// A shaft along the network's channel, displaced sideways by `side` (m, along x).
orifice::Shaft channel_shaft(const orifice::OrificeModel& m, double side) {
  orifice::Shaft sh;
  sh.W = m.entry - 0.2 * m.axis + Vec3(side, 0, 0);
  sh.u = m.axis;
  sh.length = 0.3;
  sh.radius = 0.011;
  return sh;
}

// least-squares time constant of y(t) = A exp(-t / tau) over the samples
double fit_time_constant(const std::vector<double>& t, const std::vector<double>& y) {
  double n = 0, st = 0, sl = 0, stt = 0, stl = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!(y[i] > 0.0)) continue;
    const double l = std::log(y[i]);
    n += 1;
    st += t[i];
    sl += l;
    stt += t[i] * t[i];
    stl += t[i] * l;
  }
  const double slope = (n * stl - st * sl) / (n * stt - st * st);
  return -1.0 / slope;
}

TEST(Relaxation, ProbeReactionDecaysWithTheRelaxationTime) {
  // creep off: the probe steps 0.3 mm sideways in the foam and is held; the reaction
  // relaxes from the contacts' instantaneous push to the network's equilibrium
  OrificeConfig cfg = orifice::default_config(OrificeType::foam);
  orifice::set(cfg, "long_term_ratio", 1.0);
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::relax(m, st, channel_shaft(m, 0.0));
  const orifice::Shaft sh = channel_shaft(m, 3e-4);
  const double dt = 1e-3;
  std::vector<double> fx;
  for (int k = 0; k < 400; ++k) fx.push_back(orifice::step(m, st, sh, dt).F.x());
  const double f_inf = fx.back();
  std::vector<double> t, y;
  // the load of step k is that of the state after k steps
  for (int k = 1; k <= static_cast<int>(3 * net(m).relaxation_time / dt); ++k) {
    t.push_back(k * dt);
    y.push_back(std::abs(fx[k] - f_inf));
  }
  const double tau = fit_time_constant(t, y);
  std::printf("relaxation: fitted %.3f ms against relaxation_time %.3f ms (reaction %.3f -> %.3f N)\n",
              tau * 1e3, net(m).relaxation_time * 1e3, fx[0], f_inf);
  EXPECT_NEAR(tau, net(m).relaxation_time, 0.10 * net(m).relaxation_time);
  EXPECT_GT(std::abs(fx[0] - f_inf), 0.1 * std::abs(f_inf));  // a real transient
}

// One node on a standard-linear-solid anchor, pushed by a soft contact: a nearly
// constant load. Analytic: an SLS (k, r k, tau_s) in series with the contact k_c
// creeps with a single time constant tau_s (k_c + k) / (k_c + r k), from
// x0 = k_c p / (k_c + k) to x_inf = k_c p / (k_c + r k) (tau_s / r as k_c -> 0).
TEST(Creep, OneElementFollowsTheAnalyticSlsCurve) {
  orifice::NetworkModel n;
  n.type = OrificeType::foam;
  const double radius = 0.011, p = 0.01, k = 1000.0, kc = 20.0;
  n.rest = {Vec3(radius - p, 0.1, 0.0)};
  n.anchors = {orifice::Anchor{0, n.rest[0], k}};
  n.wall = {0};
  n.wall_area = {1e-4};
  n.contact_stiffness = kc;
  n.relaxation_time = 0.01;
  n.long_term_ratio = 0.4;
  n.creep_time = 1.0;
  const orifice::OrificeModel m = orifice::network_orifice(n);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.W = Vec3(0, 0, 0);
  sh.u = Vec3::UnitY();
  sh.radius = radius;
  const double r = net(m).long_term_ratio;
  const double x0 = kc * p / (kc + k), x_inf = kc * p / (kc + r * k);
  const double tau_c = net(m).creep_time * (kc + k) / (kc + r * k);
  const double dt = 1e-3;
  double worst = 0.0;
  std::vector<double> ts, ys;
  for (int i = 1; i <= 8000; ++i) {
    orifice::step(m, st, sh, dt);
    const double t = i * dt;
    const double x = net(st).x[0].x() - net(m).rest[0].x();
    if (t < 10 * net(m).relaxation_time) continue;  // the node's own fast relaxation
    const double analytic = x_inf - (x_inf - x0) * std::exp(-t / tau_c);
    worst = std::max(worst, std::abs(x - analytic) / (x_inf - x0));
    if (t > 0.5 && t < 6.0) {
      ts.push_back(t);
      ys.push_back(x_inf - x);
    }
  }
  // the simulated curve's own time constant, against the analytic one
  const double tau_fit = fit_time_constant(ts, ys);
  std::printf("SLS element: fitted creep time %.3f s against %.3f s analytic (tau_s / r = %.3f s), worst "
              "deviation %.2f %% of the creep\n",
              tau_fit, tau_c, net(m).creep_time / r, 100 * worst);
  EXPECT_LT(worst, 0.05);
  EXPECT_NEAR(tau_fit, tau_c, 0.02 * tau_c);
}

TEST(Creep, NetworkReactionFollowsTheAnalyticSlsCurve) {
  // the foam with stiff contacts (the probe imposes the wall's displacement): every
  // spring and anchor shares E_inf / E0 and tau_s, so the reaction to a held 0.3 mm
  // step relaxes as one SLS: R(t) = R_inf + (R0 - R_inf) exp(-t / tau_s), R_inf = r R0
  OrificeConfig cfg = orifice::default_config(OrificeType::foam);
  orifice::set(cfg, "contact_stiffness", 1e5);
  orifice::set(cfg, "plateau_strain", 0.0);
  orifice::set(cfg, "static_friction", 0.0);
  orifice::set(cfg, "friction", 0.0);
  orifice::set(cfg, "long_term_ratio", 0.5);
  orifice::set(cfg, "creep_time", 1.0);
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::relax(m, st, channel_shaft(m, 0.0));
  const double base = orifice::step(m, st, channel_shaft(m, 0.0), 1e-3).F.x();
  orifice::relax(m, st, channel_shaft(m, 0.0));
  // the network's instantaneous (E0) reaction to the step: a creep-free twin
  OrificeConfig elastic = cfg;
  orifice::set(elastic, "long_term_ratio", 1.0);
  const orifice::OrificeModel m0 = orifice::build_orifice(elastic);
  orifice::OrificeState s0 = orifice::initial_state(m0);
  const orifice::Shaft sh = channel_shaft(m, 3e-4);
  orifice::relax(m0, s0, channel_shaft(m, 0.0));
  double R0 = 0.0;
  for (int i = 0; i < 300; ++i) R0 = orifice::step(m0, s0, sh, 1e-3).F.x() - base;  // 30 relaxation times
  const double r = net(m).long_term_ratio, tau_s = net(m).creep_time;
  const double dt = 1e-3;
  double worst = 0.0, R_end = 0.0;
  for (int i = 1; i <= 4000; ++i) {
    const double R = orifice::step(m, st, sh, dt).F.x() - base;
    const double t = (i - 1) * dt;
    R_end = R;
    if (t < 0.1) continue;  // ten relaxation times: the nodes' own transient
    const double analytic = r * R0 + (1 - r) * R0 * std::exp(-t / tau_s);
    worst = std::max(worst, std::abs(R - analytic) / std::abs(analytic));
  }
  std::printf("SLS network: R0 %.4f N, R(4 s) %.4f N (analytic %.4f N), worst deviation %.2f %%\n", R0, R_end,
              r * R0 + (1 - r) * R0 * std::exp(-3.999 / tau_s), 100 * worst);
  EXPECT_LT(worst, 0.05);
}

TEST(Friction, PulledBlockBreaksAwayAtStaticFriction) {
  // one wall node on an anchor, pressed by the shaft, the shaft pulled slowly along
  // its axis: the friction force grows (stick) to mu_s N, then drops to mu_k N (slip)
  orifice::NetworkModel n;
  n.type = OrificeType::foam;
  const double radius = 0.011;
  n.rest = {Vec3(radius - 1e-3, 0.1, 0.0)};
  n.anchors = {orifice::Anchor{0, n.rest[0], 200.0}};
  n.wall = {0};
  n.wall_area = {1e-4};
  n.contact_stiffness = 2000.0;
  n.static_friction = 0.3;
  n.friction = 0.2;
  n.friction_stiffness = 2000.0;
  n.relaxation_time = 0.01;
  const orifice::OrificeModel m = orifice::network_orifice(n);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.u = Vec3::UnitY();
  sh.radius = radius;
  const double v = 1e-3, dt = 1e-3;  // 1 mm/s
  double peak = 0.0, N_at_peak = 0.0, last_ratio = 0.0;
  for (int i = 0; i < 5000; ++i) {
    sh.W = Vec3(0, v * i * dt, 0);
    sh.v_W = Vec3(0, v, 0);
    const orifice::Load l = orifice::step(m, st, sh, dt);
    const double axial = std::abs(l.F.y()), N = std::abs(l.F.x());
    if (axial > peak) {
      peak = axial;
      N_at_peak = N;
    }
    last_ratio = axial / N;
  }
  std::printf("pulled block: peak friction %.4f N at N = %.4f N (mu_s N = %.4f N), sliding mu %.4f\n", peak,
              N_at_peak, net(m).static_friction * N_at_peak, last_ratio);
  EXPECT_NEAR(peak, net(m).static_friction * N_at_peak, 0.02 * net(m).static_friction * N_at_peak);
  EXPECT_NEAR(last_ratio, net(m).friction, 0.02 * net(m).friction);
}

TEST(Friction, WallIsDraggedAlongBySlowInsertionThenHeld) {
  // the probe slides 4 mm into the foam at 2 mm/s, then stops: the wall nodes it
  // touches are dragged along (the tissue shears), as far as mu_s allows, and stay
  OrificeConfig cfg = orifice::default_config(OrificeType::foam);
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh = channel_shaft(m, 0.0);
  const Vec3 W0 = sh.W;
  orifice::relax(m, st, sh);
  auto mean_axial = [&] {
    double s = 0;
    for (auto w : net(m).wall) s += (net(st).x[w] - net(m).rest[w]).dot(m.axis);
    return s / static_cast<double>(net(m).wall.size());
  };
  const double v = 2e-3, dt = 1e-3;
  std::vector<double> along;
  for (int i = 1; i <= 4000; ++i) {
    const bool moving = i <= 2000;
    sh.W = W0 + (moving ? v * i * dt : v * 2.0) * m.axis;
    sh.v_W = moving ? Vec3(v * m.axis) : Vec3::Zero();
    orifice::step(m, st, sh, dt);
    along.push_back(mean_axial());
  }
  std::printf("wall dragged: %.4f mm at 0.5 s, %.4f mm at 2 s (stop), %.4f mm at 4 s\n", along[499] * 1e3,
              along[1999] * 1e3, along.back() * 1e3);
  EXPECT_GT(along[499], 0.0);
  EXPECT_GT(along[1999], 1e-5);          // dragged into the channel by > 10 um
  EXPECT_LT(along[1999], 2e-3);          // but slipping: far less than the 4 mm insertion
  EXPECT_LT(std::abs(along.back() - along[2999]), 0.05 * along[1999]);  // held at rest
}

TEST(Friction, DraggedWallFollowsTheInsertionThenItsShearRelaxes) {
  // the foam with creep (E_inf / E0 = r, tau_s): the probe slides 1 mm in at 1 mm/s
  // and stops. While it moves, the wall nodes follow it along the shaft; once it
  // stops, stiction holds them and the tissue's shear relaxes: the axial force on the
  // shaft decays to a long-term value. An SLS held through elastic springs (the stick
  // springs) relaxes with a time between tau_s (stiff springs) and tau_s / r (soft
  // ones), to a fraction of its force between r and 1 (above r by the part the
  // springs' compliance and the wall's pre-stress hold elastically), whatever the
  // stiffnesses: the test checks both bounds. Nothing slides back.
  OrificeConfig cfg = orifice::default_config(OrificeType::foam);
  orifice::set(cfg, "long_term_ratio", 0.5);
  orifice::set(cfg, "creep_time", 1.0);
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh = channel_shaft(m, 0.0);
  const Vec3 W0 = sh.W;
  orifice::relax(m, st, sh);
  const double base = orifice::step(m, st, sh, 1e-3).F.dot(m.axis);
  orifice::relax(m, st, sh);
  auto mean_axial = [&] {
    double s = 0;
    for (auto w : net(m).wall) s += (net(st).x[w] - net(m).rest[w]).dot(m.axis);
    return s / static_cast<double>(net(m).wall.size());
  };
  const double v = 1e-3, dt = 1e-3, travel = 1e-3;
  const int moving_steps = static_cast<int>(travel / v / dt), hold_steps = 10000;
  std::vector<double> along, t, F;
  for (int i = 1; i <= moving_steps + hold_steps; ++i) {
    const bool moving = i <= moving_steps;
    sh.W = W0 + (moving ? v * i * dt : travel) * m.axis;
    sh.v_W = moving ? Vec3(v * m.axis) : Vec3::Zero();
    const double Fa = orifice::step(m, st, sh, dt).F.dot(m.axis) - base;
    along.push_back(mean_axial());
    if (!moving) {
      t.push_back((i - moving_steps) * dt);
      F.push_back(Fa);
    }
  }
  // followed: the wall moved along with the probe, monotonically, while it moved
  for (int i = 1; i < moving_steps; ++i) EXPECT_GE(along[i], along[i - 1] - 1e-9) << "step " << i;
  const double F_inf = F.back();
  std::vector<double> tt, yy;
  constexpr double kSkip = 0.05;  // five relaxation times: the nodes' own transient
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < kSkip || t[i] > 4.0) continue;
    tt.push_back(t[i]);
    yy.push_back(std::abs(F[i] - F_inf));
  }
  const double tau = fit_time_constant(tt, yy);
  // the creep's own start: its curve from kSkip on, extrapolated back to the stop
  const std::size_t at = static_cast<std::size_t>(std::lround(kSkip / dt)) - 1;
  const double F0 = F_inf + (F[at] - F_inf) * std::exp(t[at] / tau);
  const double r = net(m).long_term_ratio, tau_s = net(m).creep_time;
  std::printf("dragged wall: %.4f mm along at the stop (probe 1 mm), %.4f mm after 10 s; axial force %.4f -> "
              "%.4f N (%.3f), decay %.3f s (tau_s %.2f s, tau_s / r %.2f s), r tau / tau_s = %.3f\n",
              along[moving_steps - 1] * 1e3, along.back() * 1e3, F0, F_inf, F_inf / F0, tau, tau_s, tau_s / r,
              r * tau / tau_s);
  EXPECT_GT(along[moving_steps - 1], 1e-5);           // dragged in by more than 10 um
  EXPECT_GT(tau, 0.9 * tau_s);
  EXPECT_LT(tau, 1.1 * tau_s / r);
  EXPECT_GT(F_inf / F0, 0.95 * r);  // no more relaxation than the material has
  EXPECT_LT(F_inf / F0, 0.9);       // a real relaxation
  EXPECT_NEAR(along.back(), along[moving_steps - 1], 0.05 * along[moving_steps - 1]);  // held
}

TEST(Settle, EveryPhysicalSceneIsAtRestAfterSettling) {
  for (const char* f : {"scenes/orifices/fulcrum.yaml", "scenes/orifices/foam.yaml", "scenes/orifices/rectal.yaml"}) {
    const Scene s = load_scene(scene_path(f), {"time.duration=10", "render.times=[0]",
                                               "trials=[{name: hold, delta_T: [0, 0, 0], mode: locked}]"});
    const auto m = sim::make_model(s);
    sim::Trial trial(m, s.trials[0]);
    const Vec3 T0 = trial.tip();
    const sim::TrialResult r = trial.finish();
    // the largest excursion over the hold, not only where it ends: a tip that swings
    // and comes back has not settled
    double drift = 0.0;
    for (const auto& smp : r.log) drift = std::max(drift, (smp.T - T0).norm());
    std::printf("%s: settled in %.3f s, largest tip drift %.4f mm in 10 s (%.4f mm at the end)\n", f,
                r.settle_time, drift * 1e3, (r.log.back().T - T0).norm() * 1e3);
    ASSERT_FALSE(r.log.empty()) << f;
    EXPECT_LT(drift, 0.05 * kMm) << f;
    EXPECT_LE(r.settle_time, s.settle + 1e-9) << f;
  }
}

}  // namespace
}  // namespace keyhole::testing
