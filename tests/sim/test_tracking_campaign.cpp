// The estimator comparison and the tracking outputs: a sweep over the estimators whose
// variants are campaigns over noise seeds (a reduced scenes/tracking/estimators.yaml on
// the linear plant), the tracking statistics of the sweep table and the summary, the
// time out of the image's view, and the per-trial tracking plot.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/outputs.hpp"
#include "io/scene_file.hpp"
#include "io/sweep.hpp"
#include "loop_theory.hpp"
#include "plot/plot.hpp"
#include "plot/tracking_plot.hpp"
#include "sim/run.hpp"
#include "sensor/sensor.hpp"
#include "sim/stats.hpp"
#include "orifice/orifice.hpp"
#include "target/target.hpp"

namespace keyhole::testing {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// ---- the statistics --------------------------------------------------------------------

sim::TrialResult tracked(double rms, double max, double within, std::optional<double> from,
                         std::optional<double> lag) {
  sim::TrialResult r;
  sim::TrackingResult k;
  k.rms_error = rms;
  k.max_error = max;
  k.within_tolerance = within;
  k.from = from;
  k.mean_lag = lag;
  r.tracking = k;
  return r;
}

TEST(TrackingStats, MeanSpreadIntervalAndCounts) {
  std::vector<sim::TrialResult> rs = {tracked(1e-3, 2e-3, 0.5, 1.0, 0.2), tracked(2e-3, 5e-3, 0.25, {}, {}),
                                      tracked(3e-3, 4e-3, 0.75, 2.0, 0.4), sim::TrialResult{}};
  std::vector<const sim::TrialResult*> ptrs;
  for (const auto& r : rs) ptrs.push_back(&r);
  const auto t = sim::tracking_stats(ptrs, 11);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->trials, 3);  // the trial without tracking metrics is not one
  EXPECT_EQ(t->reached, 2);
  EXPECT_DOUBLE_EQ(t->rms_mean, 2e-3);
  EXPECT_DOUBLE_EQ(t->rms_sd, 1e-3);  // n - 1
  EXPECT_DOUBLE_EQ(t->max_error, 5e-3);
  EXPECT_DOUBLE_EQ(t->within_tolerance, 0.5);
  ASSERT_TRUE(t->mean_lag);
  EXPECT_DOUBLE_EQ(*t->mean_lag, 0.3);  // over the trials with a lag
  // the mean's resamples lie between the smallest and largest value; the interval
  // holds the mean and repeats for the same seed
  EXPECT_GE(t->rms_lo, 1e-3);
  EXPECT_LE(t->rms_lo, t->rms_mean);
  EXPECT_GE(t->rms_hi, t->rms_mean);
  EXPECT_LE(t->rms_hi, 3e-3 * (1.0 + 1e-12));
  const auto u = sim::tracking_stats(ptrs, 11);
  EXPECT_EQ(t->rms_lo, u->rms_lo);
  EXPECT_EQ(t->rms_hi, u->rms_hi);
  EXPECT_FALSE(sim::tracking_stats({&rs[3]}, 11));
}

TEST(TrackingStats, IntervalShrinksAsOneOverRootN) {
  // the bootstrap interval of a mean of n values of sd s is about 2 x 1.96 s / sqrt(n)
  for (int n : {10, 40}) {
    std::vector<sim::TrialResult> rs;
    for (int i = 0; i < n; ++i) rs.push_back(tracked(1e-3 * (1.0 + (i % 2 ? 0.5 : -0.5)), 0, 0, {}, {}));
    std::vector<const sim::TrialResult*> ptrs;
    for (const auto& r : rs) ptrs.push_back(&r);
    const auto t = sim::tracking_stats(ptrs, 5);
    const double sd_pop = 0.5e-3;  // of the bootstrap's resampling (population sd)
    const double want = 2.0 * 1.96 * sd_pop / std::sqrt(static_cast<double>(n));
    EXPECT_NEAR(t->rms_hi - t->rms_lo, want, 0.2 * want) << n;
  }
}

// ---- the estimator comparison on the linear plant ----------------------------------------

// scenes/tracking/estimators.yaml reduced: the linear plant J = diag(-0.5, 1, -0.5) with
// the fulcrum-like guess diag(-1, 1, -1), a stiff type-1 loop (kp 600, kd 300, ki 0),
// a 2 mm, 0.2 Hz target seen at 20 Hz, 50 ms late with 0.1 mm of noise; 10 noise seeds
// (campaign indexes) of a 3 mm move per estimator
constexpr const char* kScene = R"(name: estimators_linear
seed: 3
time: {duration: 12.0, dt: 0.001}
orifice: {type: jacobian, jacobian: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]}
controller:
  type: adaptive
  kp: 600
  ki: 0
  kd: 300
  J_hat0: [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
sensors:
  target: {rate_hz: 20, latency_s: 0.05, noise_sd: 1.0e-4}
target: {type: sine, amplitude: [0.002, 0, 0.001], frequency_hz: 0.2}
metrics: {tolerance: 1.0e-3}
output: {log_dt: 0.05, probe_hold: 0.2}
campaign: {trials_per_controller: 10, controllers: [adaptive], distance: 0.003, start_box: [0, 0, 0]}
sweep:
  metric: rms_tracking_error
  variants:
    - {controller.estimator: {type: fixed}}
    - {controller.estimator: {type: broyden}}
    - {controller.estimator: {type: dynamic_broyden}}
    - {controller.estimator: {type: rls}}
    - {controller.estimator: {type: kalman}}
)";

struct Comparison {
  Scene scene;
  std::vector<std::vector<sim::TrialResult>> results;
  io::SweepTable table;
};

const Comparison& comparison() {
  static const Comparison c = [] {
    Comparison c;
    c.scene = parse_scene(kScene, "estimators_linear.yaml");
    for (const SweepVariant& v : c.scene.sweep.variants)
      c.results.push_back(sim::run_scene(sim::build_model(*v.scene), 2));
    c.table = io::sweep_table(c.scene, c.results);
    return c;
  }();
  return c;
}

TEST(EstimatorComparison, TheTableIsThePerTrialSummaries) {
  const Comparison& c = comparison();
  ASSERT_EQ(c.table.rows.size(), 5u);
  ASSERT_EQ(c.table.groups, std::vector<ControllerType>{ControllerType::adaptive});
  ASSERT_EQ(c.table.tracked, std::vector<bool>{true});
  for (std::size_t v = 0; v < 5; ++v) {
    const auto& t = c.table.rows[v].groups[0].tracking;
    ASSERT_TRUE(t) << v;
    ASSERT_EQ(t->trials, 10);
    double sum = 0.0, max = 0.0, within = 0.0;
    for (std::size_t i = 0; i < 10; ++i) {
      const sim::TrialResult& r = c.results[v][i];
      ASSERT_TRUE(r.tracking);
      EXPECT_EQ(t->rms[i], r.tracking->rms_error);
      sum += r.tracking->rms_error;
      max = std::max(max, r.tracking->max_error);
      within += r.tracking->within_tolerance;
    }
    EXPECT_DOUBLE_EQ(t->rms_mean, sum / 10.0);
    EXPECT_EQ(t->max_error, max);
    EXPECT_DOUBLE_EQ(t->within_tolerance, within / 10.0);
    // the summary's campaign block of the variant has the same statistics
    const auto j = nlohmann::json::parse(io::summary_json(*c.scene.sweep.variants[v].scene, c.results[v]));
    EXPECT_DOUBLE_EQ(j["campaign"]["controllers"]["adaptive"]["tracking"]["rms_error_mm"]["mean"].get<double>(),
                     1e3 * t->rms_mean);
  }
  const std::string csv = io::sweep_csv(c.table);
  EXPECT_NE(csv.find(",adaptive_tracking_trials,adaptive_tracking_reached,adaptive_rms_error_mm,"
                     "adaptive_rms_error_sd_mm,adaptive_rms_error_ci_lo_mm,adaptive_rms_error_ci_hi_mm,"
                     "adaptive_max_error_mm,adaptive_within_tolerance,adaptive_mean_lag_s\n"),
            std::string::npos);
  const auto j = nlohmann::json::parse(io::sweep_json(c.table));
  EXPECT_EQ(j["variants"][3]["controllers"]["adaptive"]["tracking"]["trials"], 10);
  // the plot draws the table's numbers: per variant the mean and its interval, then each trial
  const fs::path dir = fs::temp_directory_path() / ("keyhole sweep tracking " + std::to_string(getpid()));
  fs::remove_all(dir);
  const auto rep = plot::write_sweep_tracking_plot(dir, c.table, "");
  EXPECT_NE(std::find(rep.written.begin(), rep.written.end(), "plots/sweep_tracking.gp"), rep.written.end());
  std::istringstream dat(slurp(dir / "plots" / "sweep_tracking.dat"));
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(dat, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    rows.emplace_back();
    for (double x; ls >> x;) rows.back().push_back(x);
  }
  ASSERT_EQ(rows.size(), 5u + 50u);
  for (std::size_t v = 0; v < 5; ++v) {
    const auto& t = *c.table.rows[v].groups[0].tracking;
    EXPECT_EQ(rows[v][1], 1e3 * t.rms_mean);
    EXPECT_EQ(rows[v][2], 1e3 * t.rms_lo);
    EXPECT_EQ(rows[v][3], 1e3 * t.rms_hi);
    for (std::size_t i = 0; i < 10; ++i) EXPECT_EQ(rows[5 + 10 * v + i][1], 1e3 * t.rms[i]);
  }
  fs::remove_all(dir);
  // the sweep's metric is each variant's mean RMS, in mm
  EXPECT_DOUBLE_EQ(*io::sweep_metric(c.table, c.table.rows[3].groups[0]),
                   1e3 * c.table.rows[3].groups[0].tracking->rms_mean);
}

TEST(EstimatorComparison, LeastSquaresEstimatorsBeatAWrongFixedEstimate) {
  // The tip law through J_hat has the loop gain J J_hat^-1: 0.5 across the shaft for the
  // wrong fixed guess, 1 once an estimator has learned J. The type-1 loop (mass aside)
  // passes the target through 1 / (tau s + 1) with tau = c / (g kp), so a sine of
  // angular frequency w leaves an error of amplitude |X| w tau / sqrt(1 + (w tau)^2):
  // the fixed guess's (tau doubled) is larger by the ratio of the two.
  const Comparison& c = comparison();
  const auto& rows = c.table.rows;
  const auto rms = [&](std::size_t v) { return *rows[v].groups[0].tracking; };
  const sim::WorldModel m = sim::build_model(*c.scene.sweep.variants[0].scene);
  const double cw = w_damping(m);
  const double w = 2.0 * std::numbers::pi * 0.2;
  const auto amp = [&](double tau) { return w * tau / std::sqrt(1.0 + w * w * tau * tau); };
  const double want = amp(2.0 * cw / kKp) / amp(cw / kKp);
  const char* names[] = {"fixed", "broyden", "dynamic_broyden", "rls", "kalman"};
  for (std::size_t v = 0; v < 5; ++v)
    std::printf("%-16s RMS %.4g mm [%.4g, %.4g], max %.4g mm, within %.3g, lag %.4g s, final |J_hat - J| %.3g\n",
                names[v], 1e3 * rms(v).rms_mean, 1e3 * rms(v).rms_lo, 1e3 * rms(v).rms_hi, 1e3 * rms(v).max_error,
                rms(v).within_tolerance, rms(v).mean_lag.value_or(-1),
                (c.results[v][0].final_J_hat - orifice::plant_jacobian(m.scene.orifice)).norm());
  for (std::size_t v : {3u, 4u}) {
    // disjoint intervals: better over the seeds, not by chance
    EXPECT_LT(rms(v).rms_hi, rms(0).rms_lo) << names[v];
    const double ratio = rms(0).rms_mean / rms(v).rms_mean;
    std::printf("fixed / %s: %.3g, type-1 theory %.3g\n", names[v], ratio, want);
    EXPECT_NEAR(ratio, want, 0.2 * want) << names[v];
    // the estimate itself: the entries the motion excites (across the shaft) learned
    for (const sim::TrialResult& r : c.results[v]) {
      const Mat3 d = r.final_J_hat - orifice::plant_jacobian(m.scene.orifice);
      EXPECT_LT(std::hypot(d(0, 0), d(2, 2)), 0.05) << names[v] << " " << r.name;
    }
  }
}

TEST(EstimatorComparison, SameBytesForAnyThreadCount) {
  const Comparison& c = comparison();
  const Scene& v = *c.scene.sweep.variants[3].scene;
  const auto one = sim::run_scene(sim::build_model(v), 1);
  EXPECT_EQ(io::summary_json(v, one), io::summary_json(v, c.results[3]));
}

// ---- time out of view ----------------------------------------------------------------

TEST(TimeOutOfView, CountsTheTrueTargetOutsideTheBox) {
  // The wrist law with delta_T = 0 holds the tip at T0 whatever the image says, so the
  // target seen from the probe is its sine alone, a sin(w t) along u = R^T x (R the
  // probe's orientation): outside a box of half-width h while |a sin| u_i > h on some
  // axis, a fraction 1 - (2 / pi) asin(h / (a max_i |u_i|)) of whole periods.
  Scene s = loop_scene_base(0.0);
  s.duration = 8.0;
  orifice::set(s.orifice, "jacobian", Mat3(Vec3(-0.5, 1.0, -0.5).asDiagonal()));
  s.trials[0].controller.type = ControllerType::wrist;
  s.trials[0].controller.J_hat0 = orifice::plant_jacobian(s.orifice);
  const double a = 4e-3, h = 2e-3;
  TargetConfig g;
  g.type = TargetType::sine;
  target::set(g, "amplitude", Vec3(Vec3(a, 0, 0)));
  target::set(g, "frequency_hz", 0.5);
  s.trials[0].target = g;
  s.sensors.target = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.target, "frame", "probe");
  sim::TrialResult r = sim::run_trial(sim::build_model(s), s.trials[0]);
  EXPECT_FALSE(r.time_out_of_view);  // no field of view: nothing to be out of
  EXPECT_EQ(io::summary_json(s, {r}).find("time_out_of_view_s"), std::string::npos);

  sensor::set(s.sensors.target, "fov.shape", "box");
  sensor::set(s.sensors.target, "fov.half_size", Vec3(h, h, h));
  const sim::WorldModel m = sim::build_model(s);
  r = sim::run_trial(m, s.trials[0]);
  ASSERT_TRUE(r.time_out_of_view);
  const Vec3 u = m.frames0.f[6].linear().transpose() * Vec3::UnitX();
  const double want = s.duration * (1.0 - 2.0 / std::numbers::pi * std::asin(h / (a * u.cwiseAbs().maxCoeff())));
  std::printf("out of view %.4g s of %.4g s, predicted %.4g s\n", *r.time_out_of_view, s.duration, want);
  EXPECT_NEAR(*r.time_out_of_view, want, 0.01);  // 10 steps
  EXPECT_NE(io::summary_json(s, {r}).find("\"time_out_of_view_s\""), std::string::npos);
}

// ---- the per-trial tracking plot ---------------------------------------------------------

TEST(TrackingPlot, WrittenForMeasuredTrialsOnly) {
  const fs::path root = fs::temp_directory_path() / ("keyhole tracking plot " + std::to_string(getpid()));
  fs::remove_all(root);
  Scene s = loop_scene_base(0.0);
  s.duration = 1.0;
  s.log_dt = 0.01;
  sim::TrialResult still = sim::run_trial(sim::build_model(s), s.trials[0]);
  auto rep = plot::write_plots(root / "a", s, {still}, "");
  for (const auto& f : rep.written) EXPECT_EQ(f.find("_tracking"), std::string::npos) << f;

  TargetConfig g;
  g.type = TargetType::sine;
  target::set(g, "amplitude", Vec3(Vec3(1e-3, 0, 0)));
  target::set(g, "frequency_hz", 1.0);
  s.trials[0].target = g;
  s.sensors.target = sensor::config(SensorType::sampled);
  sensor::set(s.sensors.target, "rate_hz", 20.0);
  sensor::set(s.sensors.target, "noise_sd", 1e-4);
  const sim::TrialResult moving = sim::run_trial(sim::build_model(s), s.trials[0]);
  ASSERT_TRUE(moving.measured);
  rep = plot::write_plots(root / "b", s, {moving}, "");
  EXPECT_NE(std::find(rep.written.begin(), rep.written.end(), "plots/t_tracking.gp"), rep.written.end());
  // the data: true target, measured target, tip (mm from the true target at t = 0), errors
  std::istringstream dat(slurp(root / "b" / "plots" / "t_tracking.dat"));
  std::string line;
  std::size_t row = 0;
  const Vec3 ref = moving.log.front().X;
  while (std::getline(dat, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::vector<double> v;
    for (double x; ls >> x;) v.push_back(x);
    ASSERT_EQ(v.size(), 15u);
    const sim::Sample& smp = moving.log[row++];
    EXPECT_EQ(v[0], smp.t);
    EXPECT_NEAR(v[1], 1e3 * (smp.X.x() - ref.x()), 1e-12);
    EXPECT_NEAR(v[4], 1e3 * (smp.T_d.x() - ref.x()), 1e-12);
    EXPECT_NEAR(v[7], 1e3 * (smp.T.x() - ref.x()), 1e-12);
    EXPECT_NEAR(v[13], 1e3 * (smp.X - smp.T).norm(), 1e-12);
  }
  EXPECT_EQ(row, moving.log.size());
  if (plot::gnuplot_available()) {
    rep = plot::write_plots(root / "c", s, {moving});
    EXPECT_TRUE(fs::exists(root / "c" / "plots" / "t_tracking.png"));
    EXPECT_TRUE(rep.warnings.empty());
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace keyhole::testing
