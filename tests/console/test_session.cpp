// The console's session, the one implementation behind the stdin console and
// `keyhole serve`: the modes' stop rules, what a stopped trial answers, reset, the
// streamed run, the callers' order and rights.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "console/session.hpp"
#include "io/scene_file.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"

namespace keyhole::console {
namespace {

const std::string kFig07 = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/paper/fig07.yaml";

std::shared_ptr<const sim::WorldModel> model(const std::vector<std::string>& sets = {}) {
  return sim::make_model(load_scene(kFig07, sets));
}

// submits one line from the controlling pipe and runs the session until it is idle
std::vector<Event> run(Session& s, const std::string& line, Order order = Order::ordered, int caller = 0) {
  std::vector<Event> out;
  s.submit(caller, order, Right::control, nullptr, line, out);
  for (int i = 0; i < 1000000 && s.busy(); ++i) s.advance(0.01, out);
  return out;
}

const Json& last(const std::vector<Event>& ev) { return ev.back().msg; }

TEST(Session, FreeModeHasNoTargetAndNoDivergence) {
  // a hand pushing the free arm moves the tip far from where it was: no divergence
  // (the old console stopped the trial here, against a target fixed at `mode free`)
  Session s(model(), "", true);
  EXPECT_TRUE(last(run(s, "mode free")).at("ok").get<bool>());
  EXPECT_FALSE(s.has_target());
  EXPECT_TRUE(last(run(s, "mode free")).at("state").at("T_d").is_null());
  run(s, "push 0 0 2");
  const Vec3 T0 = s.trial().tip();
  const Json r = last(run(s, "run 2"));
  EXPECT_TRUE(r.at("ok").get<bool>()) << r.dump();
  EXPECT_FALSE(s.trial().done());
  // farther than the 50 mm divergence threshold the adjust mode would apply
  EXPECT_GT((s.trial().tip() - T0).norm(), 0.05);
  EXPECT_DOUBLE_EQ(s.trial().time(), 2.0);
}

TEST(Session, AdjustAfterFreeTargetsTheTipWhereItIs) {
  // the arm pushed 100 mm in free mode, then adjust: the target is the tip there, not
  // where free mode began (which would be past the divergence threshold at once)
  Session s(model(), "tip", true);
  run(s, "mode free");
  run(s, "push 0 0 2");
  run(s, "step 500");
  run(s, "push 0 0 0");
  const Json r = last(run(s, "mode adjust"));
  EXPECT_LT(r.at("state").at("e_mm").get<double>(), 1e-9);
  const Json after = last(run(s, "step 500"));
  EXPECT_TRUE(after.at("ok").get<bool>()) << after.dump();
  EXPECT_FALSE(s.trial().done());
}

TEST(Session, DivergenceInAdjustAgainstTheCurrentTarget) {
  // fig09's lesson: the tip law with J_hat = I on J = diag(-0.5, 1, -0.5) runs away;
  // in adjust the trial stops, and says why
  Session s(model({"metrics.divergence=0.02", "controller.J_hat0=[[1,0,0],[0,1,0],[0,0,1]]"}), "tip", true);
  run(s, "target 0.01 0 0");
  const Json r = last(run(s, "run 20"));
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("error").get<std::string>().find("divergence"), std::string::npos) << r.dump();
  EXPECT_TRUE(s.trial().done());
  EXPECT_LT(s.trial().time(), 20.0);
}

TEST(Session, JointLimitStopsEveryMode) {
  // the free arm pushed into a joint limit stops, free mode or not
  const auto m = model();
  std::string lo = "robot.q_min=[", hi = "robot.q_max=[";
  for (int i = 0; i < 6; ++i) {
    lo += (i ? "," : "") + std::to_string(i < 3 ? m->q0[i] - 0.01 : -6.0);
    hi += (i ? "," : "") + std::to_string(i < 3 ? m->q0[i] + 0.01 : 6.0);
  }
  const std::vector<std::string> sets{lo + "]", hi + "]"};
  Session s(model(sets), "", true);
  run(s, "mode free");
  run(s, "push 0 0 5");
  const Json r = last(run(s, "run 5"));
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("error").get<std::string>().find("reached its limit"), std::string::npos) << r.dump();
  EXPECT_EQ(r.at("state").at("mode"), "free");
}

TEST(Session, AStoppedTrialRefusesToRunAndResetRestartsIt) {
  Session s(model({"metrics.divergence=0.02", "controller.J_hat0=[[1,0,0],[0,1,0],[0,0,1]]"}), "tip", true);
  run(s, "target 0.01 0 0");
  run(s, "run 20");
  ASSERT_TRUE(s.trial().done());
  const double t = s.trial().time();
  for (const char* line : {"run 1", "step 10", "step", "resume", "move 0.01 0 0"}) {
    const Json r = last(run(s, line));
    EXPECT_FALSE(r.at("ok").get<bool>()) << line;
    const std::string why = r.at("error").get<std::string>();
    EXPECT_NE(why.find("stopped"), std::string::npos) << why;
    EXPECT_NE(why.find("divergence"), std::string::npos) << why;
    EXPECT_NE(why.find("'reset' restarts"), std::string::npos) << why;
  }
  EXPECT_EQ(s.trial().time(), t);  // nothing moved
  const auto gen = s.generation();
  const Json r = last(run(s, "reset"));
  EXPECT_TRUE(r.at("ok").get<bool>());
  EXPECT_FALSE(s.trial().done());
  EXPECT_EQ(s.trial().time(), 0.0);
  EXPECT_EQ(s.generation(), gen + 1);
  EXPECT_TRUE(last(run(s, "step 5")).at("ok").get<bool>());
  EXPECT_NEAR(s.trial().time(), 5 * 0.002, 1e-12);
}

TEST(Session, TargetConvergesAndSaysSo) {
  // fig07's plant with J_hat = J: a 10 mm target is reached well within 15 s
  Session s(model(), "tip", true);
  run(s, "target 0.01 0 0");
  EXPECT_FALSE(s.converged());
  const Json r = last(run(s, "run 15"));
  EXPECT_TRUE(r.at("state").at("converged").get<bool>()) << r.dump();
  EXPECT_LT(r.at("state").at("e_mm").get<double>(), 0.05);
  // the target is relative to the start tip, not to the tip now: the same target again
  // is no move
  const Vec3 T = s.trial().tip();
  run(s, "target 0.01 0 0");
  run(s, "step 100");
  EXPECT_LT((s.trial().tip() - T).norm(), 1e-4);
}

TEST(Session, RunStreamsAStateLineEveryNSteps) {
  Session s(model(), "", true);
  const auto ev = run(s, "run 1 every 100");  // 500 steps at dt = 2 ms
  int partial = 0;
  double t_prev = 0;
  for (const auto& e : ev) {
    if (!e.partial) continue;
    ++partial;
    const double t = e.msg.at("state").at("t").get<double>();
    EXPECT_NEAR(t - t_prev, 100 * 0.002, 1e-9);
    t_prev = t;
  }
  EXPECT_EQ(partial, 5);
  EXPECT_FALSE(ev.back().partial);
  EXPECT_EQ(ev.back().msg.at("steps"), 500);
}

TEST(Session, APipesLinesWaitForTheRunButStopEndsIt) {
  Session s(model(), "", true);
  std::vector<Event> out;
  s.submit(0, Order::ordered, Right::control, nullptr, "run 100", out);
  s.advance(0.1, out);  // 50 steps of the 100 s run
  s.submit(0, Order::ordered, Right::control, nullptr, "state", out);
  EXPECT_TRUE(out.empty());  // the state waits for the run
  EXPECT_TRUE(s.busy());
  s.submit(0, Order::ordered, Right::control, nullptr, "mode adjust", out);
  s.advance(0.1, out);
  EXPECT_TRUE(out.empty());
  // a stop behind waiting lines waits too (the order is kept) ...
  s.submit(0, Order::ordered, Right::control, nullptr, "stop", out);
  EXPECT_TRUE(s.busy());
  // ... but the next run's stop, with nothing waiting, ends it at once
  Session p(model(), "", true);
  std::vector<Event> o;
  p.submit(0, Order::ordered, Right::control, nullptr, "run 100", o);
  p.advance(0.1, o);
  p.submit(0, Order::ordered, Right::control, nullptr, "stop", o);
  ASSERT_EQ(o.size(), 2u);
  EXPECT_EQ(o[0].msg.at("command"), "run");
  EXPECT_TRUE(o[0].msg.at("interrupted").get<bool>());
  EXPECT_EQ(o[0].msg.at("steps"), 50);
  EXPECT_EQ(o[1].msg.at("command"), "stop");
  EXPECT_FALSE(p.busy());
}

TEST(Session, ATerminalsCommandInterruptsTheRunAReadOnlyOneDoesNot) {
  Session s(model(), "", true);
  std::vector<Event> out;
  s.submit(0, Order::interrupting, Right::control, nullptr, "run 100", out);
  s.advance(0.1, out);
  s.submit(0, Order::interrupting, Right::control, nullptr, "state", out);
  ASSERT_EQ(out.size(), 1u);  // answered at once, the run goes on
  EXPECT_TRUE(s.busy());
  out.clear();
  s.submit(0, Order::interrupting, Right::control, nullptr, "mode adjust", out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].msg.at("interrupted").get<bool>());
  EXPECT_EQ(out[1].msg.at("command"), "mode");
  EXPECT_FALSE(s.busy());
}

TEST(Session, AWatcherMayReadButNotCommand) {
  Session s(model(), "", true);
  std::vector<Event> out;
  s.submit(7, Order::interrupting, Right::watch, 3, "mode adjust", out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].msg.at("ok").get<bool>());
  EXPECT_EQ(out[0].caller, 7);
  EXPECT_EQ(out[0].id, 3);
  EXPECT_EQ(s.trial().mode(), Mode::locked);
  out.clear();
  s.submit(7, Order::interrupting, Right::watch, 4, "state", out);
  EXPECT_TRUE(out.at(0).msg.at("ok").get<bool>());
}

TEST(Session, ResumedClockFollowsTheSpeedFactor) {
  Session s(model(), "", false);
  std::vector<Event> out;
  s.submit(0, Order::ordered, Right::control, nullptr, "speed 2", out);
  for (int i = 0; i < 10; ++i) s.advance(0.01, out);  // 0.1 s of wall time
  EXPECT_NEAR(s.trial().time(), 0.2, 0.002 + 1e-12);
  s.submit(0, Order::ordered, Right::control, nullptr, "pause", out);
  s.advance(1.0, out);
  EXPECT_NEAR(s.trial().time(), 0.2, 0.002 + 1e-12);
  // a machine that falls behind catches up by at most kMaxLag, not in one burst
  s.submit(0, Order::ordered, Right::control, nullptr, "resume", out);
  const double t = s.trial().time();
  s.advance(10.0, out);
  EXPECT_LE(s.trial().time() - t, Session::kMaxLag + 1e-9);
}

TEST(Session, ControllerAndEstimatorRebuildTheTrial) {
  Session s(model(), "", true);
  run(s, "step 10");
  const Json r = last(run(s, "controller adaptive"));
  EXPECT_EQ(r.at("controller"), "adaptive");
  EXPECT_EQ(s.config().controller.type, ControllerType::adaptive);
  EXPECT_EQ(s.trial().time(), 0.0);
  EXPECT_EQ(last(run(s, "estimator rls")).at("estimator"), "rls");
  EXPECT_EQ(s.config().controller.estimator.type, EstimatorType::rls);
  EXPECT_EQ(last(run(s, "trial wrist")).at("trial"), "wrist");
  EXPECT_EQ(s.config().controller.type, ControllerType::wrist);
  EXPECT_FALSE(last(run(s, "trial nosuch")).at("ok").get<bool>());
  EXPECT_EQ(s.trial_name(), "wrist");
}

}  // namespace
// ---- the page's aim: a target near the tip, inside the orifice's region, undone ----

const std::string kFoam = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/orifices/foam.yaml";

TEST(Session, ThePagesAimKeepsATargetNearTheTipAndInsideTheOrifice) {
  // the foam scene's start pose: the tip 0.10 m past the band's near face, on its axis
  const auto m = sim::make_model(load_scene(kFoam, {}));
  Session s(m, "", true, Aim{0.02, true});
  const Json aim = s.aim_json();
  EXPECT_DOUBLE_EQ(aim.at("reach").get<double>(), 0.02);
  EXPECT_DOUBLE_EQ(aim.at("region").at("radius").get<double>(), 0.04);  // the foam's outer radius
  const Vec3 T0 = s.trial().tip();
  // 25 mm away: beyond the reach, refused, and the target stays as it was
  Json r = last(run(s, "move 0.025 0 0"));
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("error").get<std::string>().find("within 20.0 mm of the tip"), std::string::npos) << r.dump();
  EXPECT_EQ(s.trial().mode(), Mode::locked);
  // within reach: taken, and the reply says where
  r = last(run(s, "move 0.01 0 0"));
  ASSERT_TRUE(r.at("ok").get<bool>()) << r.dump();
  EXPECT_NEAR((s.trial().tip_target() - (T0 + Vec3(0.01, 0, 0))).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.at("T_d").at(0).get<double>(), T0.x() + 0.01, 1e-12);
  EXPECT_EQ(s.undo_depth(), 0u);  // from locked: no earlier target to return to
  run(s, "run 2");
  // a second move, then undo: back to the first target
  const Vec3 first = s.trial().tip_target();
  ASSERT_TRUE(last(run(s, "move 0 0 0.01")).at("ok").get<bool>());
  EXPECT_EQ(s.undo_depth(), 1u);
  r = last(run(s, "undo"));
  ASSERT_TRUE(r.at("ok").get<bool>()) << r.dump();
  EXPECT_NEAR((s.trial().tip_target() - first).norm(), 0.0, 1e-12);
  r = last(run(s, "undo"));
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("error").get<std::string>().find("nothing to undo"), std::string::npos);
}

TEST(Session, ThePagesAimRefusesATargetOutsideTheOrificesRegion) {
  // the orifice moved so that the tip sits 5 mm past the band's near face: a target
  // 10 mm back along the channel lies before the entry; with the reach at its most, a
  // target 45 mm off the axis lies outside the radius the jaw holds the foam at
  const auto m = sim::make_model(load_scene(kFoam, {"orifice.point=[0.25, 0.295, -0.30]"}));
  Session s(m, "", true, Aim{0.2, true});
  Json r = last(run(s, "move 0 -0.01 0"));
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("error").get<std::string>().find("past the orifice's entry"), std::string::npos) << r.dump();
  r = last(run(s, "move 0.045 0 0"));
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("error").get<std::string>().find("within the orifice's region, 40.0 mm of its axis"),
            std::string::npos)
      << r.dump();
  EXPECT_TRUE(last(run(s, "move 0.035 0 0")).at("ok").get<bool>());
  // the terminal's console keeps its own rule: any target within 0.2 m
  Session t(m, "", true);
  EXPECT_TRUE(t.aim_json().at("region").is_null());
  EXPECT_TRUE(last(run(t, "move 0 -0.01 0")).at("ok").get<bool>());
}

}  // namespace keyhole::console
