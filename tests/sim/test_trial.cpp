// Trial mechanics: the modes of paper §II-B, stopping rules and metrics.
#include <gtest/gtest.h>

#include "io/outputs.hpp"
#include "io/scene_file.hpp"
#include "paper_util.hpp"
#include "sim/metrics.hpp"
#include "orifice/orifice.hpp"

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
  orifice::set(s.orifice, "jacobian", Mat3(1e300 * Mat3::Identity()));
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

// ---- J probed during a trial (output.probe_dt) ------------------------------------

// every entry of two logs equal, bit for bit: W, T, their targets, J_hat, torques, force
void expect_same_trajectory(const sim::TrialResult& a, const sim::TrialResult& b) {
  ASSERT_EQ(a.log.size(), b.log.size());
  for (std::size_t i = 0; i < a.log.size(); ++i) {
    const auto &x = a.log[i], &y = b.log[i];
    ASSERT_EQ(x.t, y.t);
    ASSERT_TRUE(x.W == y.W && x.T == y.T && x.W_d == y.W_d && x.T_d == y.T_d) << "t = " << x.t;
    ASSERT_TRUE(x.J_hat == y.J_hat && x.tau == y.tau && x.F == y.F && x.q == y.q) << "t = " << x.t;
  }
  EXPECT_EQ(a.metrics.convergence_time, b.metrics.convergence_time);
  EXPECT_TRUE(a.final_J_hat == b.final_J_hat);
}

TEST(Probing, LeavesTheTrialUndisturbedAndFindsThePlantJ) {
  Scene s = base_scene(Mode::adjust);
  s.duration = 1.0;
  s.trials[0].controller.type = ControllerType::adaptive;
  s.trials[0].controller.J_hat0 = Vec3(-1.0, 1.0, -1.0).asDiagonal();
  orifice::set(s.orifice, "jacobian", Mat3(Vec3(-0.5, 1.0, -0.5).asDiagonal()));
  const auto off = sim::run_trial(sim::build_model(s), s.trials[0]);
  s.probe_dt = 0.25;
  s.probe_hold = 0.2;
  const auto on = sim::run_trial(sim::build_model(s), s.trials[0]);
  expect_same_trajectory(off, on);
  EXPECT_FALSE(off.probed);
  EXPECT_FALSE(off.probe_final);
  ASSERT_TRUE(on.probed);
  ASSERT_TRUE(on.probe_final);
  EXPECT_EQ(on.probe_final_t, on.end_time);  // the last sample is probed
  // the linear plant: every probe gives its J (central differences are exact)
  EXPECT_LT((on.probe_final->J - orifice::plant_jacobian(s.orifice)).norm(), 1e-9);
  for (const auto& smp : on.log) EXPECT_LT((smp.J_p - orifice::plant_jacobian(s.orifice)).norm(), 1e-9) << smp.t;
  // the summary compares the final estimate with it
  const std::string json = io::summary_json(s, {on});
  EXPECT_NE(json.find("\"J_hat_error_final_F\""), std::string::npos);
  EXPECT_EQ(io::summary_json(s, {off}).find("J_hat_error_final_F"), std::string::npos);
}

TEST(Probing, LeavesAFoamTrialUndisturbed) {
  // a physical orifice: the probe's holds run on a copy of arm and network
  Scene s = load_scene(scene_path("scenes/orifices/foam.yaml"),
                       {"time.duration=0.6", "time.settle=0.2", "render.times=[0]"});
  s.render.enabled = false;
  s.trials.resize(1);
  s.trials[0] = TrialConfig{};
  s.trials[0].name = "a";
  s.trials[0].delta_T = Vec3(0.01, 0, 0);
  s.trials[0].controller = s.controller;
  s.trials[0].controller.type = ControllerType::adaptive;
  const auto off = sim::run_trial(sim::build_model(s), s.trials[0]);
  s.probe_dt = 0.3;
  s.probe_hold = 0.3;
  const auto on = sim::run_trial(sim::build_model(s), s.trials[0]);
  expect_same_trajectory(off, on);
  ASSERT_TRUE(on.probe_final);
  // the foam's J differs from the identity and from its start probe's neighbourhood
  // only by the tissue: finite, lever-like (x and z reversed, y along the shaft ~1)
  const Mat3& J = on.probe_final->J;
  EXPECT_TRUE(J.allFinite());
  EXPECT_LT(J(0, 0), 0.0);
  EXPECT_LT(J(2, 2), 0.0);
  EXPECT_NEAR(J(1, 1), 1.0, 0.3);
}

TEST(Csv, JointsAndTheErrorSplitAlongTheChannelAxis) {
  Scene s = base_scene(Mode::adjust);
  s.duration = 0.2;
  s.orifice.axis = Vec3(0, 2, 0);  // not unit: the split uses its direction
  s.trials[0].delta_T = Vec3(0.003, 0.004, 0);
  const auto r = sim::run_trial(sim::build_model(s), s.trials[0]);
  ASSERT_FALSE(r.log.empty());
  for (const auto& smp : r.log) {
    const Vec3 err = smp.T_d - smp.T;
    EXPECT_NEAR(smp.e_axial, err.y(), 1e-15);
    EXPECT_NEAR(smp.e_lateral, std::hypot(err.x(), err.z()), 1e-15);
    EXPECT_NEAR(std::hypot(smp.e_axial, smp.e_lateral), smp.e, 1e-12);
  }
  // at t = 0 the error is the command itself: 4 mm along the axis, 3 mm across
  EXPECT_NEAR(r.log.front().e_axial, 0.004, 1e-12);
  EXPECT_NEAR(r.log.front().e_lateral, 0.003, 1e-12);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(r.log.front().q[j], s.robot.q0[j], 1e-6) << j;

  const std::string csv = io::trial_csv(r);
  const std::string header = csv.substr(0, csv.find('\n'));
  // the original columns first, in order, then the new ones; no Jp_ without probing
  EXPECT_EQ(header.rfind("t,W_x,W_y,W_z,Wd_x,Wd_y,Wd_z,T_x,T_y,T_z,Td_x,Td_y,Td_z,e,Jh_00,", 0), 0u);
  EXPECT_NE(header.find(",F_x,F_y,F_z,q_1,q_2,q_3,q_4,q_5,q_6,e_axial,e_lateral"), std::string::npos);
  EXPECT_EQ(header.find("Jp_"), std::string::npos);
  const auto cols = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
  const std::string row = csv.substr(header.size() + 1, csv.find('\n', header.size() + 1) - header.size() - 1);
  EXPECT_EQ(cols(header), 37);
  EXPECT_EQ(cols(row), 37);
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  EXPECT_EQ(csv.find("inf"), std::string::npos);
  // probing on: nine more columns, present in every row
  s.probe_dt = 0.1;
  s.probe_hold = 0.05;
  const std::string pcsv = io::trial_csv(sim::run_trial(sim::build_model(s), s.trials[0]));
  const std::string ph = pcsv.substr(0, pcsv.find('\n'));
  EXPECT_NE(ph.find(",e_lateral,Jp_00,Jp_01,Jp_02,Jp_10,Jp_11,Jp_12,Jp_20,Jp_21,Jp_22"), std::string::npos);
  EXPECT_EQ(cols(ph), 46);
  EXPECT_EQ(cols(pcsv.substr(ph.size() + 1, pcsv.find('\n', ph.size() + 1) - ph.size() - 1)), 46);
}

}  // namespace
}  // namespace keyhole::testing
