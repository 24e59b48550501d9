// Trial mechanics: the modes of paper §II-B, stopping rules and metrics.
#include <gtest/gtest.h>

#include "paper_util.hpp"
#include "sim/metrics.hpp"

namespace keyhole::testing {
namespace {

Scene base_scene(Mode mode) {
  Scene s = default_scene();
  s.name = "t";
  s.duration = 3.0;
  s.dt = 2e-3;
  TrialConfig t;
  t.name = "t";
  t.mode = mode;
  t.delta_T = Vec3(0.01, 0, 0);
  t.controller = s.controller;
  s.trials = {t};
  return s;
}

double max_wrist_drift(const sim::TrialResult& r) {
  double d = 0.0;
  for (const auto& s : r.log) d = std::max(d, (s.W - r.log.front().W).norm());
  return d;
}

TEST(Modes, LockedHoldsTheWristFromTheStart) {
  // trials start in the locked mode's steady state: no transient without a command
  Scene s = base_scene(Mode::locked);
  s.robot.gravity_compensation = 0.8;  // the integral carries the 20 % model error
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  EXPECT_LT(max_wrist_drift(r), 1e-9);
  EXPECT_EQ(r.status, sim::Status::converged);  // target = T0 in locked mode
}

TEST(Modes, FreeModeFloatsWithExactCompensation) {
  // with the instrument's weight at W the point-load compensation is exact: the arm
  // floats where it is left
  Scene s = base_scene(Mode::free);
  s.instrument.com_distance = 0.0;
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  EXPECT_LT(max_wrist_drift(r), 1e-9);
}

TEST(Modes, FreeModeSagsUnderACompensationError) {
  Scene s = base_scene(Mode::free);
  s.instrument.com_distance = 0.0;
  s.robot.gravity_compensation = 0.5;
  s.duration = 0.3;
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  // half the weight uncompensated, damped only by joint friction: W falls
  EXPECT_LT(r.log.back().W.z() - r.log.front().W.z(), -1e-3);
}

TEST(Stopping, JointLimitStopsTheTrialAsDiverged) {
  Scene s = base_scene(Mode::adjust);
  s.robot.q_max[2] = s.robot.q0[2] + 0.002;
  s.robot.q_min[2] = s.robot.q0[2] - 0.002;
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  EXPECT_EQ(r.status, sim::Status::diverged);
  EXPECT_NE(r.stop_reason.find("joint 3"), std::string::npos);
  EXPECT_LT(r.end_time, 3.0);
}

TEST(Stopping, DivergenceThresholdIsAKey) {
  Scene s = base_scene(Mode::adjust);
  s.controller.J_hat0 = Mat3::Identity();
  s.trials[0].controller.J_hat0 = Mat3::Identity();
  s.metrics.divergence = 0.02;
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  EXPECT_EQ(r.status, sim::Status::diverged);
  EXPECT_GT(r.metrics.peak_error, 0.02);
  EXPECT_LT(r.metrics.peak_error, 0.021);  // stopped at the first sample past it
}

TEST(Metrics, DefinitionsOfSpecSection7) {
  sim::MetricsAccumulator m(0.5e-3, Vec3::Zero(), Vec3(0.01, 0, 0));
  const Vec3 Td(0.01, 0, 0);
  m.add(0.0, Vec3::Zero(), Td);             // e = 10 mm
  m.add(1.0, Vec3(0.0098, 0, 0), Td);       // e = 0.2 mm: inside
  m.add(2.0, Vec3(0.0112, 0, 0), Td);       // overshoot 1.2 mm, e = 1.2 mm: outside
  m.add(3.0, Vec3(0.0103, 0, 0), Td);       // e = 0.3 mm: inside for good
  m.add(4.0, Vec3(0.0100, 0.0001, 0), Td);  // e = 0.1 mm
  const sim::MetricsResult r = m.result();
  EXPECT_NEAR(r.peak_error, 0.01, 1e-15);
  EXPECT_NEAR(r.overshoot, 0.0012, 1e-12);
  ASSERT_TRUE(r.convergence_time.has_value());
  EXPECT_EQ(*r.convergence_time, 3.0);
  EXPECT_NEAR(r.final_error, 1e-4, 1e-12);
  // ending outside the tolerance: no convergence time
  m.add(5.0, Vec3(0.02, 0, 0), Td);
  EXPECT_FALSE(m.result().convergence_time.has_value());
}

// The scene refuses |J_ij| > 1e3; built in code, a plant of J = 1e300 I drives the
// tip error past what a double holds within a few steps. The trial must stop as
// diverged before any non-finite value reaches the log or the metrics.
TEST(Stopping, OverflowingPlantStopsAsDivergedWithNothingNonFinite) {
  Scene s = base_scene(Mode::adjust);
  s.orifice.jacobian = 1e300 * Mat3::Identity();
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  EXPECT_EQ(r.status, sim::Status::diverged);
  EXPECT_FALSE(r.stop_reason.empty());
  ASSERT_FALSE(r.log.empty());
  for (const auto& x : r.log) {
    ASSERT_TRUE(std::isfinite(x.e) && x.W.allFinite() && x.W_d.allFinite() && x.T.allFinite() &&
                x.J_hat.allFinite() && x.tau.allFinite() && x.F.allFinite())
        << "t = " << x.t;
  }
  EXPECT_TRUE(std::isfinite(r.metrics.final_error));
  EXPECT_TRUE(std::isfinite(r.metrics.peak_error) && std::isfinite(r.metrics.overshoot));
  EXPECT_LT(r.end_time, 0.1);  // it stopped at once, not at the end
}

}  // namespace
}  // namespace keyhole::testing
