// Sensors: the counter-based noise, the sampled and delayed tracker, and what they do
// to the closed loop, against the loop's theory (the noise it lets through, the delay
// it can take), on the linear `jacobian` plant with the tip law and J_hat = J.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <Eigen/LU>

#include "io/outputs.hpp"
#include "paper_util.hpp"
#include "robot/kinematics.hpp"
#include "sensor/sensor.hpp"
#include "sim/trial.hpp"
#include "loop_theory.hpp"

namespace keyhole::testing {
namespace {

TEST(Noise, IsAPureFunctionOfItsKeyWithUnitVariance) {
  const sensor::NoiseKey a{3, 7, 1}, b{3, 8, 1};
  EXPECT_EQ(sensor::noise_normal(a, 12, 0), sensor::noise_normal(a, 12, 0));
  EXPECT_NE(sensor::noise_normal(a, 12, 0), sensor::noise_normal(b, 12, 0));
  // 3 x 20000 draws: mean within 4 sd of the mean's spread, variance within 4 sd of
  // its own (sd of s^2 = sqrt(2 / n))
  double sum = 0.0, sq = 0.0;
  const int n = 60000;
  for (int i = 0; i < n / 3; ++i) {
    for (std::uint64_t ax = 0; ax < 3; ++ax) {
      const double x = sensor::noise_normal(a, static_cast<std::uint64_t>(i), ax);
      sum += x;
      sq += x * x;
    }
  }
  EXPECT_LT(std::abs(sum / n), 4.0 / std::sqrt(n));
  EXPECT_LT(std::abs(sq / n - 1.0), 4.0 * std::sqrt(2.0 / n));
}

TEST(PositionSensor, DelaysHoldsAndDrops) {
  SensorConfig c = sensor::config(SensorType::sampled);
  sensor::set(c, "rate_hz", 100.0);   // every 10 steps of 1 ms
  sensor::set(c, "latency_s", 0.05);  // 50 steps
  sensor::Reader s(c, 1e-3, {1, 2, 3});
  const auto truth = [](std::int64_t k) { return Vec3(1e-3 * static_cast<double>(k), 0, 0); };
  s.start(0, truth(0));
  for (std::int64_t k = 1; k <= 200; ++k) {
    const Vec3 m = s.read(k, truth(k));
    // the last sample (a multiple of 10 steps) of the truth 50 steps before it
    const std::int64_t sample = (k / 10) * 10;
    const Vec3 want = truth(std::max<std::int64_t>(0, sample - 50));
    EXPECT_EQ(m, want) << "k = " << k;
  }
  // dropout: a Bernoulli fraction of the samples is lost
  sensor::set(c, "dropout", 0.3);
  sensor::set(c, "latency_s", 0.0);
  sensor::Reader d(c, 1e-3, {1, 2, 3});
  d.start(0, Vec3::Zero());
  const int samples = 20000;
  for (std::int64_t k = 1; k <= 10 * samples; ++k) d.read(k, truth(k));
  const double f = static_cast<double>(d.dropped()) / samples;
  EXPECT_LT(std::abs(f - 0.3), 4.0 * std::sqrt(0.3 * 0.7 / samples));
}

// The loop of these tests (loop_theory.hpp), ki = 0.
Scene loop_scene() {
  Scene s = loop_scene_base(0.0);
  s.metrics.tolerance = 5e-4;
  return s;
}

// Chi-square quantile (Wilson & Hilferty 1931), good to a fraction of a percent at
// these degrees of freedom.
double chi2_quantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

TEST(SensorNoise, FinalErrorSpreadIsTheNoiseTheLoopLetsThrough) {
  // White noise of sd sigma sampled every Ts and held has a flat spectrum sigma^2 Ts
  // (two-sided, per Hz) far below 1 / Ts. The truth's error follows it through the
  // closed loop H(s) = kp / (m s^2 + c s + kp), whose noise bandwidth
  // int |H(j 2 pi f)|^2 df = kp / (2 c) does not depend on m. So per axis, at rest:
  //   var(e) = sigma^2 Ts kp / (2 c).
  // 20 seeds x 3 axes about their means: 57 degrees of freedom, 99 % interval.
  Scene s = loop_scene();
  s.duration = 4.0;  // 8 loop time constants c / kp
  s.log_dt = s.duration;
  s.trials[0].delta_T = Vec3::Zero();  // a static target at T0
  s.sensors.tip = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.tip, "rate_hz", 100.0);
  sensor::set(s.sensors.tip, "noise_sd", 5e-4);
  const double Ts = 1.0 / sensor::number(s.sensors.tip, "rate_hz");
  const int seeds = 20;
  std::vector<Vec3> finals;
  double c = 0.0;
  for (int seed = 1; seed <= seeds; ++seed) {
    s.seed = static_cast<std::uint64_t>(seed);
    const sim::WorldModel m = sim::build_model(s);
    c = w_damping(m);
    const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
    ASSERT_NE(r.status, sim::Status::diverged);
    finals.push_back(r.log.back().T_d - r.log.back().T);
    // the measurement really was noisy: it differs from the truth by about sigma
    EXPECT_GT((r.log.back().T_m - r.log.back().T).norm(), 1e-6);
  }
  Vec3 mean = Vec3::Zero();
  for (const Vec3& e : finals) mean += e / seeds;
  double ss = 0.0;
  for (const Vec3& e : finals) ss += (e - mean).squaredNorm();
  const double dof = 3.0 * (seeds - 1);
  const double var = sensor::number(s.sensors.tip, "noise_sd") * sensor::number(s.sensors.tip, "noise_sd") * Ts * kKp / (2.0 * c);
  const double stat = ss / var;
  std::printf("final error sd %.3g um, predicted %.3g um; chi2 %.1f in [%.1f, %.1f]\n",
              1e6 * std::sqrt(ss / dof), 1e6 * std::sqrt(var), stat, chi2_quantile(dof, -2.5758),
              chi2_quantile(dof, 2.5758));
  EXPECT_GT(stat, chi2_quantile(dof, -2.5758));
  EXPECT_LT(stat, chi2_quantile(dof, 2.5758));
}

TEST(SensorLatency, StableBelowTheDelayMarginUnstableAbove) {
  // Loop gain L(s) = kp e^(-s tau) / (s (m s + c)). Without the mass, |L| = 1 at
  // w_c = kp / c with phase -pi/2: a phase margin of pi/2, lost to a delay of
  //   tau* = (pi / 2) / w_c = pi c / (2 kp).
  // The mass only lowers it, by atan(m w_c / c) / w_c (m = a few kg: < 5 %).
  Scene s = loop_scene();
  s.trials[0].delta_T = Vec3(0.01, 0, 0);
  s.sensors.tip = sensor::config(SensorType::sampled);
  const sim::WorldModel m0 = sim::build_model(s);
  const double tau_star = std::numbers::pi * w_damping(m0) / (2.0 * kKp);
  const auto run = [&](double factor, double duration) {
    Scene d = s;
    d.duration = duration;
    d.log_dt = 0.01;
    sensor::set(d.sensors.tip, "latency_s", std::round(factor * tau_star / d.dt) * d.dt);
    return sim::run_trial(sim::build_model(d), d.trials[0]);
  };
  const sim::TrialResult stable = run(0.8, 25.0);
  EXPECT_EQ(stable.status, sim::Status::converged) << "tau* = " << tau_star;
  const sim::TrialResult unstable = run(1.5, 25.0);
  EXPECT_EQ(unstable.status, sim::Status::diverged) << "tau* = " << tau_star;
  std::printf("tau* = %.3f s: at 0.8 tau* converged in %.2f s; at 1.5 tau* %s at %.2f s\n", tau_star,
              stable.metrics.convergence_time.value_or(-1.0), sim::to_string(unstable.status),
              unstable.end_time);
}

TEST(SensorCsv, LogsTheMeasurementBesideTheTruth) {
  Scene s = loop_scene();
  s.duration = 0.2;
  s.log_dt = 0.01;
  s.trials[0].delta_T = Vec3(0.001, 0, 0);
  s.sensors.tip = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.tip, "latency_s", 0.05);
  const sim::TrialResult r = sim::run_trial(sim::build_model(s), s.trials[0]);
  ASSERT_TRUE(r.measured);
  const std::string csv = io::trial_csv(r);
  EXPECT_NE(csv.find(",Wm_x,Wm_y,Wm_z,Tm_x,Tm_y,Tm_z,X_x,X_y,X_z\n"), std::string::npos);
  // the measured tip is the truth 50 ms (5 rows) before
  for (std::size_t i = 5; i < r.log.size(); ++i)
    EXPECT_EQ(r.log[i].T_m, r.log[i - 5].T) << "row " << i;
}

TEST(SensorNoise, SameBytesForAnyThreadCount) {
  // the noise is keyed by (seed, trial, stream, sample), not drawn from a shared stream
  Scene s = loop_scene();
  s.duration = 0.5;
  s.log_dt = 0.01;
  s.seed = 42;
  s.sensors.tip = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.tip, "rate_hz", 50.0);
  sensor::set(s.sensors.tip, "noise_sd", 3e-4);
  sensor::set(s.sensors.tip, "dropout", 0.2);
  s.trials.clear();
  for (int i = 0; i < 4; ++i) {
    TrialConfig t;
    t.name = "t" + std::to_string(i);
    t.controller = s.controller;
    t.controller.type = i % 2 ? ControllerType::adaptive : ControllerType::tip;
    t.delta_T = Vec3(0.002 * i, 0.001, 0);
    s.trials.push_back(t);
  }
  const sim::WorldModel m = sim::build_model(s);
  const auto one = sim::run_scene(m, 1);
  const auto two = sim::run_scene(m, 2);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) EXPECT_EQ(io::trial_csv(one[i]), io::trial_csv(two[i]));
  EXPECT_EQ(io::summary_json(s, one), io::summary_json(s, two));
  // and different trials got different noise
  EXPECT_NE(one[0].log.back().T_m - one[0].log.back().T, one[2].log.back().T_m - one[2].log.back().T);
}

TEST(Encoders, ResolutionQuantizesWhatTheControllerSees) {
  Scene s = loop_scene();
  s.duration = 0.5;
  s.log_dt = 0.01;
  s.trials[0].delta_T = Vec3(0.001, 0, 0);
  s.sensors.encoders = sensor::config(SensorType::quantized);
  sensor::set(s.sensors.encoders, "resolution_rad", 1e-3);  // rad
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
  for (const auto& row : r.log) {
    robot::Joints q = row.q;
    for (int j = 0; j < 6; ++j) q[j] = 1e-3 * std::round(q[j] / 1e-3);
    EXPECT_LT((robot::forward(m.kin, q).wrist() - row.W_m).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace keyhole::testing
