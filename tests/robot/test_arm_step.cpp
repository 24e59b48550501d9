// The arm's direct Featherstone step (robot/apollo.cpp) against Bullet's world step:
// every shipped scene's trial runs 10 s on the direct step while a second arm, on
// btMultiBodyDynamicsWorld::stepSimulation, is given the same torques at every step;
// q and qdot must agree to 1e-12 (relative) at every step. A Bullet whose world step
// does more (or other) to a multibody than the direct step repeats fails here.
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
    robot::ApolloOptions opt;
    opt.wrist_held = model->wrist_held;
    opt.dt = s.dt;
    opt.world_step = true;
    robot::ApolloSim world(model->kin, s.robot, s.instrument, model->q0, opt);
    world.set_state(d.arm.q, d.arm.qd);  // where settling left the trial's arm
    double worst = 0.0;
    std::int64_t steps = 0;
    while (trial.step()) {
      world.actuate(d.arm.tau_motor + d.arm.tau_orifice);  // what the trial's arm was given
      world.step();
      robot::Joints q, qd;
      world.read(q, qd);
      for (int j = 0; j < 6; ++j) worst = std::max({worst, rel(q[j], d.arm.q[j]), rel(qd[j], d.arm.qd[j])});
      ++steps;
      if (worst > 1e-12) break;
    }
    EXPECT_LE(worst, 1e-12) << path << " after " << steps << " steps";
    // the whole 10 s, or as far as a trial that diverges by design goes (fig09)
    if (trial.result_so_far().status != sim::Status::diverged)
      EXPECT_GE(steps, std::llround(0.99 * s.duration / s.dt)) << path;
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

}  // namespace
}  // namespace keyhole
