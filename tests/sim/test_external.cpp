// The trial's seam for a controller outside the scene (read the state, set a command,
// step): an external command reproduces the built-in laws exactly, a J_hat given from
// outside is the one the tip law uses, and bad commands change nothing.
#include <gtest/gtest.h>

#include <stdexcept>

#include "control/laws.hpp"
#include "control/linalg.hpp"
#include "io/scene_file.hpp"
#include "paper_util.hpp"
#include "io/execute.hpp"
#include "sim/trial.hpp"
#include "orifice/orifice.hpp"

namespace keyhole {
namespace {

using testing::scene_path;

Scene fig08(const std::vector<std::string>& extra = {}) {
  std::vector<std::string> sets = {"time.duration=10"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return load_scene(scene_path("scenes/paper/fig08.yaml"), sets);
}

TrialConfig external(const Scene& s, const std::string& name) {
  for (const TrialConfig& t : s.trials)
    if (t.name == name) {
      TrialConfig e = t;
      e.controller.type = ControllerType::external;
      return e;
    }
  throw std::runtime_error("no trial " + name);
}

TEST(External, EveryControllerIsALineOfTheTable) {
  // the table is indexed by the enum, and its names are the scene's vocabulary
  const auto laws = control::laws();
  ASSERT_EQ(laws.size(), std::size(kControllerNames));
  for (std::size_t i = 0; i < laws.size(); ++i) {
    EXPECT_EQ(static_cast<std::size_t>(laws[i].type), i);
    EXPECT_STREQ(laws[i].name, kControllerNames[i]);
    EXPECT_STREQ(to_string(laws[i].type), laws[i].name);
  }
  EXPECT_EQ(control::law(ControllerType::external).adjust, nullptr);
  EXPECT_TRUE(control::law(ControllerType::adaptive).estimates);
}

TEST(External, TheTipLawWrittenOutsideReproducesTheBuiltInOne) {
  // eq. 6 computed from the trial's accessors only, given as a force at W each step
  const Scene s = fig08();
  const auto model = sim::make_model(s);
  sim::Trial builtin(model, s.trials[1]);  // "tip"
  sim::Trial outside(model, external(s, "tip"));
  const control::ControllerParams g = outside.gains();
  Vec3 integral = outside.integral();
  const Mat3 J_hat = s.trials[1].controller.J_hat0;
  double worst = 0.0;
  while (!builtin.done()) {
    ASSERT_TRUE(outside.needs_command());
    const Vec3 eps = control::guarded_solve(J_hat, outside.tip_target() - outside.tip_measured()).x;
    integral += eps * g.dt;
    sim::ExternalCommand c;
    c.f_W = g.kp * eps + g.ki * integral - g.kd * outside.wrist_velocity();
    outside.set_command(c);
    const bool more = outside.step();
    EXPECT_EQ(builtin.step(), more);
    worst = std::max(worst, (builtin.tip() - outside.tip()).norm());
  }
  EXPECT_LT(worst, 1e-12);
  const sim::TrialResult a = builtin.finish(), b = outside.finish();
  EXPECT_EQ(a.status, sim::Status::converged);
  EXPECT_EQ(b.status, a.status);
  EXPECT_NEAR(*b.metrics.convergence_time, *a.metrics.convergence_time, 1e-9);
}

TEST(External, AWristTargetGoesThroughTheScenesPi) {
  // the wrist law is the PI towards W_d = W0 + J_hat^-1 dT (eq. 5): the same W_d given
  // from outside is the same trial, bit for bit
  const Scene s = fig08();
  const auto model = sim::make_model(s);
  sim::Trial builtin(model, s.trials[0]);  // "wrist"
  sim::Trial outside(model, external(s, "wrist"));
  const Vec3 W_d = outside.wrist() + control::guarded_solve(s.trials[0].controller.J_hat0, s.trials[0].delta_T).x;
  while (!builtin.done()) {
    sim::ExternalCommand c;
    c.W_d = W_d;
    outside.set_command(c);
    outside.step();
    builtin.step();
    ASSERT_EQ(builtin.tip(), outside.tip()) << "t = " << builtin.time();
  }
  // open loop at the tip: J J_hat^-1 dT = 5 mm of the 10 mm move (paper, Fig. 8)
  EXPECT_NEAR((outside.tip() - outside.tip_target()).norm(), 0.005, 2e-4);
}

TEST(External, AJHatFromOutsideIsTheOneTheTipLawUses) {
  // fig08's tip trial with the true J given each step equals the trial whose J_hat0 is J
  const Scene s = fig08();
  const Scene exact = fig08({"trials.1.controller.J_hat0=[[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]"});
  const auto model = sim::make_model(s);
  const auto model_exact = sim::make_model(exact);
  sim::Trial given(model, s.trials[1]);
  sim::Trial reference(model_exact, exact.trials[1]);
  sim::Trial wrong(model, s.trials[1]);
  double gap = 0.0, apart = 0.0;
  while (!reference.done()) {
    sim::ExternalCommand c;
    c.J_hat = orifice::plant_jacobian(s.orifice);
    given.set_command(c);
    given.step();
    reference.step();
    wrong.step();
    gap = std::max(gap, (given.tip() - reference.tip()).norm());
    apart = std::max(apart, (wrong.tip() - reference.tip()).norm());
  }
  EXPECT_EQ(gap, 0.0);
  EXPECT_GT(apart, 1e-4);  // the scene's own J_hat0 is wrong by 2x: another transient
  EXPECT_EQ(given.J_hat(), orifice::plant_jacobian(s.orifice));
}

TEST(External, BadCommandsChangeNothing) {
  const Scene s = fig08();
  const auto model = sim::make_model(s);
  sim::Trial t(model, external(s, "tip"));
  const double t0 = t.time();
  const Vec3 T0 = t.tip();
  // stepped without a command
  EXPECT_THROW(t.step(), std::logic_error);
  // a J_hat alone is no command for an external law
  sim::ExternalCommand only_J;
  only_J.J_hat = Mat3::Identity();
  t.set_command(only_J);
  EXPECT_THROW(t.step(), std::logic_error);
  sim::ExternalCommand nan;
  nan.f_W = Vec3(0.0, std::nan(""), 0.0);
  EXPECT_THROW(t.set_command(nan), std::invalid_argument);
  sim::ExternalCommand both;
  both.f_W = Vec3::Zero();
  both.W_d = t.wrist();
  EXPECT_THROW(t.set_command(both), std::invalid_argument);
  EXPECT_EQ(t.time(), t0);
  EXPECT_EQ(t.tip(), T0);
  // a good one steps
  sim::ExternalCommand hold;
  hold.W_d = t.wrist();
  t.set_command(hold);
  EXPECT_TRUE(t.step());
  EXPECT_GT(t.time(), t0);
  // and holds for one step only
  EXPECT_THROW(t.step(), std::logic_error);
}

TEST(External, ATrialKeepsItsModelAlive) {
  // the trial owns a share of the model: dropping every other handle is safe
  sim::Trial* t = nullptr;
  {
    auto model = sim::make_model(fig08());
    t = new sim::Trial(model, model->scene.trials[1]);
  }
  for (int i = 0; i < 100; ++i) t->step();
  EXPECT_EQ(t->model().scene.name, "fig08");
  const sim::TrialResult r = t->result();  // the result so far; the trial goes on
  EXPECT_TRUE(t->step());
  EXPECT_EQ(r.log.back().t, 100 * t->model().scene.dt);
  delete t;
}

TEST(External, TheCommandLineRefusesAnExternalTrial) {
  // its commands come from a program: keyhole run has none to give
  const Scene s = fig08({"trials.1.controller.type=external"});
  sim::RunPlan plan;
  std::string why;
  ASSERT_TRUE(sim::plan_run(s, {}, plan, why));
  try {
    io::check_runnable(plan);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].path, "trials.1.controller.type");
    EXPECT_EQ(e.diagnostics()[0].loc.line, 22);  // the trial's line in fig08.yaml
  }
  ASSERT_TRUE(sim::plan_run(s, {"wrist"}, plan, why));
  EXPECT_NO_THROW(io::check_runnable(plan));
}

}  // namespace
}  // namespace keyhole
