// The arm's direct Featherstone step (robot/apollo.cpp) against Bullet's world step:
// every shipped scene's trial runs 10 s on the direct step, its fixed bodies lumped
// into the links they hang from (the trials' arm). At every step two arms of the
// unlumped chain (one Bullet link per DH link and the instrument) are put in the
// trial arm's state and given its torques: one steps on
// btMultiBodyDynamicsWorld::stepSimulation, one on the direct step. The trial arm's
// q and qdot after the step must be the world's to 1e-12 (relative): the same rigid
// bodies, rounding apart. The unlumped direct step must be the world's to the bit: the
// same calls in the same order; a Bullet whose world step does more, or other, to a
// multibody than the direct step repeats fails here. (Each step from the trial's
// state: left to run open loop beside the trial, a free wrist's rounding grows, as a
// pendulum held up by the tissue lets it, past 1e-12 in a few seconds.)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/scene_file.hpp"
#include "robot/apollo.hpp"
#include "sim/model.hpp"
#include "orifice/orifice.hpp"
#include "sim/trial.hpp"

namespace keyhole {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> shipped_scenes() {
  std::vector<std::string> out;
  for (const auto& dir : fs::directory_iterator(fs::path(KEYHOLE_SOURCE_DIR) / "scenes"))
    for (const auto& f : fs::directory_iterator(dir.path()))
      if (f.path().extension() == ".yaml") out.push_back(f.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

double rel(double a, double b) { return std::abs(a - b) / std::max(1.0, std::max(std::abs(a), std::abs(b))); }

TEST(ArmStep, DirectStepIsTheWorldsStepForEveryShippedScene) {
  const auto scenes = shipped_scenes();
  ASSERT_GE(scenes.size(), 10u);
  for (const std::string& path : scenes) {
    Scene s = load_scene(path);
    s.duration = std::min(s.duration, 10.0);
    s.render.enabled = false;  // no captures, no probes: the arm alone matters here
    s.probe_dt = 0.0;
    // the finite-element foam at twice its element size: the arm's step does not
    // depend on the tissue's refinement, and its settle's preloads cost a solve each
    if (s.orifice.type == OrificeType::fem) orifice::set(s.orifice, "element_size", 0.005);
    // a mesh of one's own (the pelvis: 11 883 tetrahedra) has no element size to
    // coarsen: its settle's preloads (seconds each) are left out, and 2 s do
    if (!s.orifice.mesh_file.empty()) {
      s.settle = 0.0;
      s.duration = std::min(s.duration, 2.0);
    }
    const auto model = sim::make_model(s);
    // the first trial that moves (adjust), else the first
    std::size_t pick = 0;
    for (std::size_t i = 0; i < s.trials.size(); ++i)
      if (s.trials[i].mode == Mode::adjust) {
        pick = i;
        break;
      }
    sim::Trial trial(model, s.trials[pick]);
    const sim::TrialData& d = trial.data();
    ASSERT_FALSE(d.arm.sim->world_step()) << path << ": trials take the direct step";
    ASSERT_LT(d.arm.sim->multibody_links(), 6 + (s.instrument.mass > 0.0 ? 1 : 0)) << path << ": lumped";
    robot::ApolloOptions opt;
    opt.wrist_held = model->wrist_held;
    opt.dt = s.dt;
    opt.lump_fixed_links = false;
    robot::ApolloSim direct(model->kin, s.robot, s.instrument, model->q0, opt);
    opt.world_step = true;
    robot::ApolloSim world(model->kin, s.robot, s.instrument, model->q0, opt);
    ASSERT_EQ(world.multibody_links(), 6 + (s.instrument.mass > 0.0 ? 1 : 0));
    double worst = 0.0;
    bool same_bits = true;
    std::int64_t steps = 0;
    for (;;) {
      world.set_state(d.arm.q, d.arm.qd);  // the trial arm's state before its step
      direct.set_state(d.arm.q, d.arm.qd);
      if (!trial.step()) break;
      const robot::Joints tau = d.arm.tau_motor + d.arm.tau_orifice;  // what the trial's arm was given
      // and the load's stiffness the trial's implicit step took (a quasi-static
      // tissue's): the world's step has no implicit load, so there the unlumped direct
      // step stands in for it
      const Mat6* K = d.tissue.load.has_stiffness ? &d.arm.K_orifice : nullptr;
      world.actuate(tau);
      world.step();
      direct.actuate(tau);
      direct.set_load_stiffness(K);
      direct.step();
      robot::Joints q, qd, q_direct, qd_direct;
      world.read(q, qd);
      direct.read(q_direct, qd_direct);
      if (K) q = q_direct, qd = qd_direct;
      same_bits = same_bits && q_direct == q && qd_direct == qd;
      for (int j = 0; j < 6; ++j) worst = std::max({worst, rel(q[j], d.arm.q[j]), rel(qd[j], d.arm.qd[j])});
      ++steps;
      if (worst > 1e-12 || !same_bits) break;
    }
    EXPECT_LE(worst, 1e-12) << path << " after " << steps << " steps";
    EXPECT_TRUE(same_bits) << path << ": the unlumped direct step left the world's after " << steps << " steps";
    // the whole 10 s, or as far as a trial that diverges by design goes (fig09)
    if (trial.result_so_far().status != sim::Status::diverged) {
      EXPECT_GE(steps, std::llround(0.99 * s.duration / s.dt)) << path;
    }
    std::printf("%s: %lld steps, worst relative difference %.3g\n", fs::path(path).filename().c_str(),
                static_cast<long long>(steps), worst);
  }
}

TEST(ArmStep, TheReasonIsSaid) {
  robot::ApolloOptions o;
  EXPECT_NE(std::string(robot::arm_step_reason(o)).find("direct"), std::string::npos);
  o.world_step = true;
  EXPECT_NE(std::string(robot::arm_step_reason(o)).find("world"), std::string::npos);
}

// The linearly implicit load (ApolloSim::set_load_stiffness). A joint-space spring
// tau = -K (q - q_ref) on every joint, given to the arm explicitly (evaluated at the
// step's start), as a stiff tissue's push is: the semi-implicit Euler step is stable
// only while omega dt < 2 on the lightest mode (the instrument's roll, ~1e-4 kg m^2).
struct SpringRun {
  double worst = 0.0;  // rad, largest |q - q_ref| over the run
  std::vector<double> roll;  // q6 - q_ref6, every step
  std::vector<robot::Joints> dq;  // q - q_ref, every step
};

SpringRun spring_run(double k, bool implicit, int steps) {
  Scene s = load_scene(std::string(KEYHOLE_SOURCE_DIR) + "/scenes/examples/minimal.yaml");
  s.render.enabled = false;
  const auto model = sim::make_model(s);
  robot::ApolloOptions opt;
  opt.dt = 1e-3;
  robot::ApolloSim arm(model->kin, s.robot, s.instrument, model->q0, opt);
  const robot::Joints q_ref = model->q0;
  robot::Joints q = q_ref + robot::Joints::Constant(0.01), qd = robot::Joints::Zero();
  arm.set_state(q, qd);
  const Mat6 K = k * Mat6::Identity();
  SpringRun r;
  for (int i = 0; i < steps; ++i) {
    arm.read(q, qd);
    arm.actuate(-K * (q - q_ref));
    if (implicit) arm.set_load_stiffness(&K);
    arm.step();
    arm.read(q, qd);
    if (!q.allFinite()) {
      r.worst = INFINITY;
      break;
    }
    r.worst = std::max(r.worst, (q - q_ref).cwiseAbs().maxCoeff());
    r.roll.push_back(q[5] - q_ref[5]);
    r.dq.push_back(q - q_ref);
  }
  return r;
}

TEST(ArmStep, AStiffLoadTakenImplicitlyStaysStable) {
  // k = 1000 N m/rad on the roll's ~1e-4 kg m^2: omega dt ~ 3, past the explicit limit
  const SpringRun ex = spring_run(1000.0, false, 2000), im = spring_run(1000.0, true, 2000);
  std::printf("stiff spring, 2 s: explicit worst %.3g rad, implicit %.3g rad\n", ex.worst, im.worst);
  EXPECT_GT(ex.worst, 1.0) << "the explicit step should have diverged (else the test proves nothing)";
  // the implicit one swings about where the spring holds the arm against gravity
  // (the last half second's mean) and never further from it than it started
  ASSERT_EQ(im.dq.size(), 2000u);
  robot::Joints rest = robot::Joints::Zero();
  for (std::size_t i = 1500; i < 2000; ++i) rest += im.dq[i] / 500.0;
  const double start = (robot::Joints::Constant(0.01) - rest).cwiseAbs().maxCoeff();
  double farthest = 0.0;
  for (const robot::Joints& d : im.dq) farthest = std::max(farthest, (d - rest).cwiseAbs().maxCoeff());
  std::printf("implicit: %.3g rad from rest at the start, %.3g at most\n", start, farthest);
  EXPECT_LE(farthest, 1.001 * start);
  EXPECT_LE((im.dq.back() - rest).cwiseAbs().maxCoeff(), 0.01 * start) << "a stiff mode the step damps out";
}

TEST(ArmStep, ASoftLoadTakenImplicitlyIsTheExplicitStep) {
  // omega dt ~ 0.03 on the roll: both steps are accurate; they agree to a few per cent
  // of the swing (the implicit step's frequency error is O((omega dt)^2))
  const SpringRun ex = spring_run(0.1, false, 3000), im = spring_run(0.1, true, 3000);
  ASSERT_EQ(ex.roll.size(), im.roll.size());
  double diff = 0.0, swing = 0.0;
  for (std::size_t i = 0; i < ex.roll.size(); ++i) {
    diff = std::max(diff, std::abs(ex.roll[i] - im.roll[i]));
    swing = std::max(swing, std::abs(ex.roll[i]));
  }
  std::printf("soft spring, 3 s: roll swing %.3g rad, largest difference %.3g rad\n", swing, diff);
  EXPECT_GT(swing, 0.005);
  EXPECT_LE(diff, 0.05 * swing);
}

TEST(ArmStep, NoStiffnessIsTheExplicitStepToTheBit) {
  Scene s = load_scene(std::string(KEYHOLE_SOURCE_DIR) + "/scenes/examples/minimal.yaml");
  const auto model = sim::make_model(s);
  robot::ApolloOptions opt;
  robot::ApolloSim a(model->kin, s.robot, s.instrument, model->q0, opt), b(model->kin, s.robot, s.instrument, model->q0, opt);
  robot::Joints qa, qda, qb, qdb;
  for (int i = 0; i < 500; ++i) {
    const robot::Joints tau = robot::Joints::Constant(0.01 * std::sin(0.01 * i));
    a.actuate(tau);
    b.actuate(tau);
    b.set_load_stiffness(nullptr);
    a.step();
    b.step();
  }
  a.read(qa, qda);
  b.read(qb, qdb);
  EXPECT_EQ(qa, qb);
  EXPECT_EQ(qda, qdb);
}

}  // namespace
}  // namespace keyhole
