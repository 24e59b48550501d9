// The physical orifices against theory (the lever model), the paper's claims (a
// moving pivot in the foam, > 20 mm of insertion-point motion in the rectum, lower
// forces with a passive wrist) and physics (no energy from nowhere).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "orifice/orifice.hpp"
#include "io/outputs.hpp"
#include "sim/paper_util.hpp"

namespace keyhole::testing {
namespace {

constexpr double kMm = 1e-3;

// distance from point A to the line through W and T
double line_distance(const Vec3& A, const Vec3& W, const Vec3& T) {
  const Vec3 u = (T - W).normalized();
  const Vec3 d = A - W;
  return (d - u.dot(d) * u).norm();
}

sim::Probe probe_at(const sim::WorldModel& m, const Vec3& offset) {
  TrialConfig t;
  t.name = "probe";
  t.mode = Mode::locked;
  t.controller = m.scene.controller;
  t.start_offset = offset;
  sim::Trial trial(m, t);
  return sim::measure_jacobian(m, t, trial.snapshot());
}

TEST(Fulcrum, MeasuredJacobianIsTheLeverModel) {
  const Scene s = load_scene(scene_path("scenes/orifices/fulcrum.yaml"));
  const sim::WorldModel m = sim::build_model(s);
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
  const sim::WorldModel m = sim::build_model(s);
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
  const double band = s.orifice.network.sections[0].length;  // 20 mm
  std::printf("foam pivot along the channel: %.2f .. %.2f mm (band 0 .. %.0f mm)\n", lo * 1e3,
              hi * 1e3, band * 1e3);
  EXPECT_GE(hi - lo, 5 * kMm);
  EXPECT_GE(lo, -5 * kMm);
  EXPECT_LE(hi, band + 5 * kMm);
}

TEST(Rectal, InsertionPointMovesAndJIsFullAndPoseDependent) {
  const Scene s = load_scene(scene_path("scenes/orifices/rectal.yaml"));
  const sim::WorldModel m = sim::build_model(s);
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
  EXPECT_GT(hi - lo, 20 * kMm) << "insertion point range " << lo << " .. " << hi;
  EXPECT_GE(off_diag, 0.05);
  EXPECT_GE(change, 0.05);
}

// total energy with the actuators off: gravity pulls the arm through the tissue;
// joint and tissue damping may only take energy out
void expect_no_energy_gain(OrificeType type) {
  Scene s = default_scene();
  s.name = "energy";
  s.orifice = default_orifice(type);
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
  const sim::WorldModel m = sim::build_model(s);
  sim::Trial trial(m, s.trials[0]);
  double running_min = trial.energy(), worst_rise = 0.0, e0 = running_min;
  int steps = 0;
  while (trial.step()) {
    ++steps;
    const double e = trial.energy();
    ASSERT_TRUE(std::isfinite(e));
    worst_rise = std::max(worst_rise, e - running_min);
    running_min = std::min(running_min, e);
  }
  // semi-implicit Euler and the explicit coupling: a few mJ at most
  EXPECT_LT(worst_rise, 0.02) << to_string(type);
  EXPECT_LT(running_min, e0 - 0.1) << "the arm should have fallen and lost energy";
  EXPECT_EQ(steps + 1, 60000);  // the last call ends the trial
  EXPECT_NEAR(trial.time(), 60.0, 1e-9);
  std::printf("%s: energy %.3f J -> %.3f J, worst rise %.2e J\n", to_string(type), e0, running_min, worst_rise);
}

TEST(Energy, FulcrumNeverGainsEnergy) { expect_no_energy_gain(OrificeType::fulcrum); }
TEST(Energy, FoamNeverGainsEnergy) { expect_no_energy_gain(OrificeType::foam); }
TEST(Energy, RectalNeverGainsEnergy) { expect_no_energy_gain(OrificeType::rectal); }

TEST(Energy, NetworkRelaxesMonotonicallyEvenBeyondTheRelaxationTime) {
  // the implicit step has no stability limit: at 5 relaxation times a step, a shaft
  // pressed off-centre and held, the network relaxes monotonically to rest
  const orifice::OrificeModel m = orifice::build_orifice(default_orifice(OrificeType::foam));
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.W = m.entry - 0.2 * m.axis + Vec3(0.003, 0, 0);
  sh.u = m.axis;
  sh.length = 0.3;
  double prev = orifice::energy(m, st, sh);
  for (int k = 0; k < 2000; ++k) {
    orifice::step(m, st, sh, 5.0 * m.relaxation_time);
    const double e = orifice::energy(m, st, sh);
    EXPECT_LE(e, prev + 1e-12) << "step " << k;
    prev = e;
  }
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
  EXPECT_LT(passive.max_orifice_force, rigid.max_orifice_force);
  std::printf("max orifice force: passive %.3f N, rigid %.3f N\n", passive.max_orifice_force,
              rigid.max_orifice_force);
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
  // the paper measured 5x; sound physics gives less here (README, "The experiment")
  EXPECT_GT(ratio, 1.05);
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
