// Moving targets on the linear `jacobian` plant with the tip law and J_hat = J: the
// loop's type (the steady error on a ramp), feed-forward, and the tracking metrics,
// against the loop's theory. In W the loop is m W'' + c W' = kp eps + ki int(eps),
// c = kd + the joints' friction seen at W (near isotropic at q0, small beside kd).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include <Eigen/LU>

#include "io/outputs.hpp"
#include "paper_util.hpp"
#include "sim/target.hpp"
#include "sim/trial.hpp"
#include "sensor/sensor.hpp"
#include "loop_theory.hpp"
#include "orifice/orifice.hpp"
#include "target/target.hpp"

namespace keyhole::testing {
namespace {

constexpr double kV = 2e-3;  // m/s, the ramp's speed

// the loop of loop_theory.hpp
Scene loop_scene(double ki, double duration) {
  Scene s = loop_scene_base(ki);
  s.name = "track";
  s.duration = duration;
  s.log_dt = 0.01;
  return s;
}

// the steady tip error of a ramp at v through damping C at W: J C J^-1 v / kp
Vec3 ramp_lag(const sim::WorldModel& m, const Mat3& C) {
  const Mat3& J = orifice::plant_jacobian(m.scene.orifice);
  return J * C * J.inverse() * Vec3(kV, 0, 0) / kKp;
}

// a target moving at kV along x from t = 0
TargetConfig ramp() {
  TargetConfig g;
  g.type = TargetType::path;
  target::set_list(g, "times", {0.0, 100.0});
  target::set_points(g, "points", {Vec3::Zero(), Vec3(100.0 * kV, 0, 0)});
  return g;
}

struct LoopRun {
  sim::TrialResult r;
  double c = 0.0;
};

LoopRun run(Scene s, const TargetConfig& g) {
  s.trials[0].target = g;
  const sim::WorldModel m = sim::build_model(s);
  LoopRun out{sim::run_trial(m, s.trials[0]), w_damping(m)};
  return out;
}

// the error target - T at the end, less the same trial's with a static target (the
// residual of gravity compensation that ki = 0 leaves)
Vec3 ramp_error(const Scene& s, const TargetConfig& g, double* c = nullptr) {
  const LoopRun moving = run(s, g), still = run(s, TargetConfig{});
  if (c) *c = moving.c;
  const auto& a = moving.r.log.back();
  const auto& b = still.r.log.back();
  return (a.X - a.T) - (b.X - b.T);
}

TEST(Tracking, TypeOneLoopLagsARampByCVOverKp) {
  // ki = 0: one integrator (the plant's). On a ramp at v the steady W error makes the
  // force that drives the damping, kp eps = c v: e = c v / kp.
  // With C = kd I + the joints' friction (a matrix), e = J C J^-1 v / kp.
  const Scene s = loop_scene(0.0, 8.0);
  const Vec3 e = ramp_error(s, ramp());
  const sim::WorldModel m = sim::build_model(s);
  const Vec3 want = ramp_lag(m, kKd * Mat3::Identity() + friction_at_w(m));
  std::printf("type 1: steady error %.4g mm, c v / kp = %.4g mm\n", 1e3 * e.x(), 1e3 * want.x());
  EXPECT_LT((e - want).norm(), 0.1 * want.norm());
}

TEST(Tracking, TypeTwoLoopFollowsARampWithNoSteadyError) {
  // ki > 0 adds the second integrator: the ramp error decays to zero. Poles of
  // c s^2 + kp s + ki (the mass aside) at -1 +- 1j for ki = kp = 2 c: 20 s is ~20 e-folds.
  const Scene s = loop_scene(kKp, 20.0);
  double c = 0.0;
  const Vec3 e = ramp_error(s, ramp(), &c);
  const double type_one = c * kV / kKp;
  std::printf("type 2: steady error %.3g mm (type 1 would be %.3g mm)\n", 1e3 * e.norm(), 1e3 * type_one);
  EXPECT_LT(e.norm(), 0.01 * type_one);
}

TEST(Tracking, FeedForwardRemovesTheDampingsLag) {
  // with the target's velocity fed forward through J_hat^-1, kd acts on the velocity
  // error: only the joints' friction F is left to lag, e = J F J^-1 v / kp
  const Scene s = loop_scene(0.0, 8.0);
  TargetConfig g = ramp();
  double c = 0.0;
  const Vec3 plain = ramp_error(s, g, &c);
  g.feed_forward = true;
  const Vec3 ff = ramp_error(s, g);
  const sim::WorldModel m = sim::build_model(s);
  const Vec3 want_v = ramp_lag(m, friction_at_w(m));
  const double want = want_v.x();
  const LoopRun a = run(s, ramp()), b = run(s, g);
  std::printf("feed-forward: steady error %.4g mm (without %.4g mm, (c - kd) v / kp = %.4g mm); "
              "tracking RMS %.4g mm (without %.4g mm)\n",
              1e3 * ff.x(), 1e3 * plain.x(), 1e3 * want, 1e3 * b.r.tracking->rms_error,
              1e3 * a.r.tracking->rms_error);
  // a 10 um figure: to 40 %, as J_r (hence the friction at W) changes along the ramp
  EXPECT_LT((ff - want_v).norm(), 0.4 * want_v.norm());
  EXPECT_LT(ff.norm(), 0.05 * plain.norm());
  ASSERT_TRUE(a.r.tracking && b.r.tracking);
  EXPECT_LT(b.r.tracking->rms_error, 0.2 * a.r.tracking->rms_error);
}

TEST(Tracking, MeanLagOfASineIsTheLoopsPhaseDelay) {
  // the type-1 loop (mass aside) passes X through 1 / (tau s + 1), tau = c / kp; the
  // error e = X tau s / (tau s + 1), and its fit e ~ lag v gives
  //   lag = Re(e / v) = tau / (1 + (w tau)^2).
  Scene s = loop_scene(0.0, 20.0);
  TargetConfig g;
  g.type = TargetType::sine;
  target::set(g, "amplitude", Vec3(Vec3(2e-3, 1e-3, 0.0)));
  target::set(g, "frequency_hz", 0.1);
  const LoopRun a = run(s, g);
  ASSERT_TRUE(a.r.tracking);
  const double tau = a.c / kKp, w = 2.0 * std::numbers::pi * target::number(g, "frequency_hz");
  const double want = tau / (1.0 + w * w * tau * tau);
  std::printf("sine: mean lag %.4g s, predicted %.4g s; RMS %.4g mm, within tolerance %.3g\n",
              a.r.tracking->mean_lag.value_or(-1), want, 1e3 * a.r.tracking->rms_error,
              a.r.tracking->within_tolerance);
  ASSERT_TRUE(a.r.tracking->mean_lag);
  EXPECT_NEAR(*a.r.tracking->mean_lag, want, 0.1 * want);
  // the error's amplitude: |X| w tau / sqrt(1 + (w tau)^2), RMS over a sine = amp / sqrt 2
  const double rms = target::vec3(g, "amplitude").norm() * w * tau / std::sqrt(1.0 + w * w * tau * tau) / std::sqrt(2.0);
  EXPECT_NEAR(a.r.tracking->rms_error, rms, 0.15 * rms);
}

TEST(Tracking, TheTargetsImageIsSampledDelayedAndNoisy) {
  // sensors.target at 20 Hz, 50 ms late: T_d is the true target of 50 ms before the
  // last image, held for 50 ms; with noise, T_d strays from it by about sigma
  Scene s = loop_scene(0.0, 2.0);
  s.log_dt = 0.001;
  s.sensors.target = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.target, "rate_hz", 20.0);
  sensor::set(s.sensors.target, "latency_s", 0.05);
  s.trials[0].target = ramp();
  sim::TrialResult r = run(s, ramp()).r;
  for (std::size_t i = 100; i < r.log.size(); ++i) {
    const std::size_t image = i / 50 * 50;  // rows are 1 ms apart: the last image
    EXPECT_LT((r.log[i].T_d - r.log[image - 50].X).norm(), 1e-12) << "row " << i;
  }
  sensor::set(s.sensors.target, "noise_sd", 3e-4);
  r = run(s, ramp()).r;
  double sq = 0.0;
  int n = 0;
  for (std::size_t i = 100; i < r.log.size(); i += 50, ++n) sq += (r.log[i].T_d - r.log[i - 50].X).squaredNorm();
  const double sd = std::sqrt(sq / (3.0 * n));
  EXPECT_NEAR(sd, 3e-4, 0.3 * 3e-4);  // 36 images x 3 axes
}

TEST(TargetMotion, PathsInterpolateAndHold) {
  TargetConfig g;
  g.type = TargetType::path;
  target::set_list(g, "times", {1.0, 2.0, 4.0});
  target::set_points(g, "points", {Vec3(0, 0, 0), Vec3(1e-3, 0, 0), Vec3(1e-3, 2e-3, 0)});
  const target::TargetMotion lin(g);
  EXPECT_EQ(lin.offset(0.5), Vec3::Zero());
  EXPECT_TRUE(lin.offset(1.5).isApprox(Vec3(0.5e-3, 0, 0)));
  EXPECT_TRUE(lin.velocity(3.0).isApprox(Vec3(0, 1e-3, 0)));
  EXPECT_EQ(lin.offset(9.0), target::points(g, "points").back());
  target::set(g, "interpolation", 1.0);
  const target::TargetMotion cub(g);
  // through every point, and its velocity the derivative of its position
  for (std::size_t i = 0; i < 3; ++i) EXPECT_LT((cub.offset(target::list(g, "times")[i]) - target::points(g, "points")[i]).norm(), 1e-15);
  for (double t : {1.3, 2.5, 3.7}) {
    const Vec3 fd = (cub.offset(t + 1e-6) - cub.offset(t - 1e-6)) / 2e-6;
    EXPECT_LT((fd - cub.velocity(t)).norm(), 1e-8);
  }
}

TEST(Tracking, CsvCarriesTheTrueTargetAndTheSummaryTheMetrics) {
  Scene s = loop_scene(0.0, 1.0);
  TargetConfig g;
  g.type = TargetType::sine;
  target::set(g, "amplitude", Vec3(Vec3(1e-3, 0, 0)));
  target::set(g, "frequency_hz", 0.5);
  s.trials[0].target = g;
  const sim::TrialResult r = sim::run_trial(sim::build_model(s), s.trials[0]);
  ASSERT_TRUE(r.measured);
  EXPECT_NE(io::trial_csv(r).find(",X_x,X_y,X_z\n"), std::string::npos);
  // T_d follows the (perfectly measured) target
  EXPECT_EQ(r.log.back().T_d, r.log.back().X);
  EXPECT_NE(io::summary_json(s, {r}).find("\"mean_lag_s\""), std::string::npos);
}

}  // namespace
}  // namespace keyhole::testing
