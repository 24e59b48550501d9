// The target's image in the probe's frame (sensors.target.frame: probe): the controller
// sees only the image error e = target - T, and nothing outside the field of view. On
// the linear `jacobian` plant a moving target enters the increments of e, so a static
// Broyden on e is biased, and dynamic Broyden, which fits the target's motion beside J,
// is not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sensor/sensor.hpp"
#include "sim/trial.hpp"
#include "loop_theory.hpp"
#include "orifice/orifice.hpp"
#include "target/target.hpp"

namespace keyhole::testing {
namespace {

// the loop of loop_theory.hpp, adaptive, with a perfect image in the probe's frame
Scene image_scene(EstimatorType est, double duration) {
  Scene s = loop_scene_base(0.0);
  s.name = "image";
  s.duration = duration;
  s.log_dt = 0.01;
  s.sensors.target = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.target, "frame", "probe");
  s.controller.type = ControllerType::adaptive;
  s.controller.estimator.type = est;
  s.controller.broyden.increment = Increment::accumulated;
  s.trials[0].controller = s.controller;
  return s;
}

TargetConfig path(std::vector<double> times, std::vector<Vec3> points) {
  TargetConfig g;
  g.type = TargetType::path;
  target::set_list(g, "times", std::move(times));
  target::set_points(g, "points", std::move(points));
  return g;
}

sim::TrialResult run(const Scene& s) {
  const sim::WorldModel m = sim::build_model(s);
  return sim::run_trial(m, s.trials[0]);
}

const Mat3 kJ0Off = Vec3(-0.8, 1.2, -0.7).asDiagonal();

// the tip sent 6 mm along x while the target drifts at (1, 0.5, -1) mm/s
Scene chase(EstimatorType e, const Mat3& J_hat0) {
  Scene s = image_scene(e, 12.0);
  s.trials[0].controller.J_hat0 = J_hat0;
  s.trials[0].delta_T = Vec3(0.006, 0.0, 0.0);
  s.trials[0].target = path({0, 100}, {Vec3::Zero(), Vec3(0.1, 0.05, -0.1)});
  return s;
}

TEST(Image, StaticBroydenOnTheImageErrorIsBiasedDynamicBroydenIsNot) {
  // Chasing a moving target, W moves by J^-1 v dt while the image error stays: a
  // static fit of de to dW learns J_hat J^-1 v -> 0. Dynamic Broyden fits the drift
  // beside J. From J_hat0 = J: the static estimators leave J, dynamic Broyden stays.
  const Mat3 J = orifice::plant_jacobian(default_scene().orifice);
  const auto error = [&](EstimatorType e, const Mat3& J0) { return (run(chase(e, J0)).final_J_hat - J).norm(); };
  const double broyden = error(EstimatorType::broyden, J), rls = error(EstimatorType::rls, J);
  const double dynamic = error(EstimatorType::dynamic_broyden, J);
  // From a wrong J_hat0: dynamic Broyden corrects what the arm's moves show (the
  // directions that it never moves in independently of the target keep their error)
  const double start = (kJ0Off - J).norm();
  const double broyden_off = error(EstimatorType::broyden, kJ0Off);
  const double dynamic_off = error(EstimatorType::dynamic_broyden, kJ0Off);
  std::printf("|J_hat - J|_F, image in the probe frame, target at 1.5 mm/s: from J: broyden %.3g, rls %.3g, "
              "dynamic_broyden %.3g; from %.3g off: broyden %.3g, dynamic_broyden %.3g\n",
              broyden, rls, dynamic, start, broyden_off, dynamic_off);
  EXPECT_GT(broyden, 0.3);
  EXPECT_GT(rls, 0.3);
  EXPECT_LT(dynamic, 1e-4);
  EXPECT_GT(broyden_off, start);
  EXPECT_LT(dynamic_off, 0.5 * start);
  RecordProperty("J_hat_error_broyden", std::to_string(broyden));
  RecordProperty("J_hat_error_dynamic_broyden", std::to_string(dynamic));
}

TEST(Image, InTheProbeFrameTheTipLawSeesTheSameError) {
  // The image error brought back through the probe's orientation is target - T: the
  // tip law's trial is the robot-frame one, to rounding.
  Scene s = image_scene(EstimatorType::fixed, 3.0);
  s.controller.type = ControllerType::tip;
  s.trials[0].controller = s.controller;
  s.trials[0].delta_T = Vec3(0.004, 0, 0.002);
  const sim::TrialResult probe = run(s);
  sensor::set(s.sensors.target, "frame", "robot");
  const sim::TrialResult robot = run(s);
  ASSERT_EQ(probe.log.size(), robot.log.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < probe.log.size(); ++i) worst = std::max(worst, (probe.log[i].T - robot.log[i].T).norm());
  EXPECT_LT(worst, 1e-12);
  EXPECT_EQ(probe.status, sim::Status::converged);
}

TEST(Image, OutOfTheFieldOfViewTheArmHolds) {
  // A 10 mm box about the tip; the target jumps 20 mm away at t = 1 s for 3 s and comes
  // back. While it is out of view the tip law holds W where it lost the target: W comes
  // to rest there, and W_d is that point; back in view, the tip reaches the target.
  Scene s = image_scene(EstimatorType::fixed, 9.0);
  s.controller.type = ControllerType::tip;
  s.trials[0].controller = s.controller;
  sensor::set(s.sensors.target, "fov.shape", "box");
  sensor::set(s.sensors.target, "fov.half_size", Vec3(0.005, 0.005, 0.005));
  s.trials[0].delta_T = Vec3(0.002, 0, 0);
  s.trials[0].target = path({0, 1, 1.05, 4, 4.05}, {Vec3::Zero(), Vec3::Zero(), Vec3(0.02, 0, 0), Vec3(0.02, 0, 0), Vec3::Zero()});
  const sim::TrialResult r = run(s);
  const auto at = [&](double t) {
    const auto it = std::find_if(r.log.begin(), r.log.end(), [&](const sim::Sample& x) { return x.t >= t - 1e-9; });
    return *it;
  };
  const sim::Sample lost = at(1.5), later = at(3.9);
  // out of view from about t = 1.02 s (the box's edge): held since
  EXPECT_EQ(lost.W_d, later.W_d);
  EXPECT_LT((later.W - later.W_d).norm(), 2e-5);
  EXPECT_LT((at(3.0).W - later.W).norm(), 2e-6);  // at rest
  // the tip is at the old target (the arm had converged), far from the new one
  EXPECT_GT((later.X - later.T).norm(), 0.015);
  EXPECT_EQ(r.status, sim::Status::converged);
  std::printf("out of view: W held %.3g um from W_d; final error %.3g mm\n", 1e6 * (later.W - later.W_d).norm(),
              1e3 * r.metrics.final_error);
}

}  // namespace
}  // namespace keyhole::testing
