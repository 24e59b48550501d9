// The paper's simulations (§III-B, §IV-C; Figs. 7, 8, 9, 11) from the shipped
// scenes, against what theory and the paper say they must show.
#include <gtest/gtest.h>

#include <cmath>

#include "io/outputs.hpp"
#include "io/scene_file.hpp"
#include "paper_util.hpp"

namespace keyhole::testing {
namespace {

constexpr double kMm = 1e-3;

void expect_all_finite(const sim::TrialResult& r) {
  for (const auto& s : r.log) {
    ASSERT_TRUE(std::isfinite(s.t) && s.W.allFinite() && s.W_d.allFinite() && s.T.allFinite() &&
                s.T_d.allFinite() && std::isfinite(s.e) && s.J_hat.allFinite() &&
                s.tau.allFinite() && s.F.allFinite())
        << "non-finite sample at t = " << s.t;
  }
}

TEST(PaperFig07, BothLawsConvergeAndTheirTipTrajectoriesCoincide) {
  const auto rs = run_file("scenes/paper/fig07.yaml");
  const auto& w = by_name(rs, "wrist");
  const auto& t = by_name(rs, "tip");
  for (const auto* r : {&w, &t}) {
    EXPECT_EQ(r->status, sim::Status::converged) << r->name;
    EXPECT_LT(r->metrics.final_error, 0.05 * kMm) << r->name;
    // the paper's "small overshoot ... due to the robot dynamics and integrator"
    EXPECT_GT(r->metrics.overshoot, 0.0);
    EXPECT_LT(r->metrics.overshoot, 0.2 * 10 * kMm);
  }
  ASSERT_EQ(w.log.size(), t.log.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < w.log.size(); ++i) worst = std::max(worst, (w.log[i].T - t.log[i].T).norm());
  EXPECT_LT(worst, 1e-6);
  // seconds-long transient, like the paper's plots
  EXPECT_GT(*t.metrics.convergence_time, 1.0);
  EXPECT_LT(*t.metrics.convergence_time, 15.0);
}

TEST(PaperFig08, WristLawStopsAtJJhatInverseDTAndTipLawConverges) {
  const auto rs = run_file("scenes/paper/fig08.yaml");
  const auto& w = by_name(rs, "wrist");
  const auto& t = by_name(rs, "tip");
  // J J_hat^-1 dT = diag(0.5, 1, 0.5) (10, 0, 0) mm = (5, 0, 0) mm
  EXPECT_NEAR(w.metrics.final_error, 5.0 * kMm, 0.02 * 5.0 * kMm);
  const Vec3 moved = w.log.back().T - w.log.front().T;
  EXPECT_NEAR(moved.x(), 5.0 * kMm, 0.02 * 5.0 * kMm);
  EXPECT_EQ(w.status, sim::Status::not_converged);
  EXPECT_EQ(t.status, sim::Status::converged);
  EXPECT_LT(t.metrics.final_error, 0.05 * kMm);
  // the imperfect decoupling changes the transient: a higher peak than Fig. 7's
  const auto f7 = run_file("scenes/paper/fig07.yaml");
  EXPECT_GT(t.metrics.overshoot, by_name(f7, "tip").metrics.overshoot);
}

TEST(PaperFig09, TipLawDivergesAndStopsCleanly) {
  const auto rs = run_file("scenes/paper/fig09.yaml");
  const auto& t = by_name(rs, "tip");
  EXPECT_EQ(t.status, sim::Status::diverged);
  EXPECT_FALSE(t.metrics.convergence_time.has_value());
  EXPECT_LT(t.end_time, 20.0);  // stopped early
  EXPECT_GE(t.metrics.peak_error, 50 * kMm);
  // it diverges by running away from the target: the tip goes the wrong way
  EXPECT_LT((t.log.back().T - t.log.front().T).x(), 0.0);
  expect_all_finite(t);
  const Scene s = load_scene(scene_path("scenes/paper/fig09.yaml"));
  const std::string json = io::summary_json(s, rs), csv = io::trial_csv(t);
  for (const char* bad : {"nan", "NaN", "inf", "Infinity"}) {
    EXPECT_EQ(json.find(bad), std::string::npos) << bad;
    EXPECT_EQ(csv.find(bad), std::string::npos) << bad;
  }
}

TEST(PaperFig11, ErrorGrowsThenTheEstimateCorrectsItselfAndTheTipConverges) {
  const auto rs = run_file("scenes/paper/fig11.yaml");
  const auto& a = by_name(rs, "adaptive");
  EXPECT_GE(a.metrics.peak_error, 1.5 * 10 * kMm);
  EXPECT_EQ(a.status, sim::Status::converged);
  EXPECT_LT(a.metrics.final_error, 0.05 * kMm);
  EXPECT_GT(a.J_hat_updates, 0);
  EXPECT_LT(a.final_J_hat(0, 0), 0.0);
  EXPECT_LT(a.final_J_hat(2, 2), 0.0);
  // the growth comes first: the peak is before the estimate has turned J_xx negative
  double t_peak = 0.0, peak = 0.0, t_flip = -1.0;
  for (const auto& s : a.log) {
    if (s.e > peak) {
      peak = s.e;
      t_peak = s.t;
    }
    if (t_flip < 0.0 && s.J_hat(0, 0) < 0.0) t_flip = s.t;
  }
  EXPECT_GT(t_flip, 0.0);
  EXPECT_LE(t_peak, t_flip + 0.1);
  expect_all_finite(a);
}

TEST(PaperFig11, AccumulatedIncrementsConvergeWithoutTheGrowth) {
  const auto rs = run_file("scenes/paper/fig11.yaml",
                           {"controller.broyden.increment=accumulated"});
  const auto& a = by_name(rs, "adaptive");
  EXPECT_EQ(a.status, sim::Status::converged);
  EXPECT_LT(a.metrics.final_error, 0.05 * kMm);
  EXPECT_LE(a.metrics.peak_error, 1.2 * 10 * kMm);
  EXPECT_LT(a.final_J_hat(0, 0), 0.0);
}

TEST(PaperFig11, ConsecutiveRuleAt1kHzWaitsTooLong) {
  // r_eps per control period is a speed: 0.1 mm / 1 ms = 0.1 m/s, reached only when
  // the divergence is already past the threshold
  const auto rs = run_file("scenes/paper/fig11.yaml", {"time.dt=0.001"});
  EXPECT_EQ(by_name(rs, "adaptive").status, sim::Status::diverged);
}

TEST(Determinism, SameSceneGivesIdenticalOutputs) {
  const Scene s = load_scene(scene_path("scenes/paper/fig11.yaml"));
  const auto a = run_file("scenes/paper/fig11.yaml");
  const auto b = run_file("scenes/paper/fig11.yaml");
  EXPECT_EQ(io::summary_json(s, a), io::summary_json(s, b));
  EXPECT_EQ(io::trial_csv(a[0]), io::trial_csv(b[0]));
}

TEST(Determinism, ThreadCountDoesNotChangeOutputs) {
  const Scene s = load_scene(scene_path("scenes/paper/fig07.yaml"));
  const auto one = run_file("scenes/paper/fig07.yaml", {}, 1);
  const auto two = run_file("scenes/paper/fig07.yaml", {}, 2);
  EXPECT_EQ(io::summary_json(s, one), io::summary_json(s, two));
  for (std::size_t i = 0; i < one.size(); ++i) EXPECT_EQ(io::trial_csv(one[i]), io::trial_csv(two[i]));
}

}  // namespace
}  // namespace keyhole::testing
