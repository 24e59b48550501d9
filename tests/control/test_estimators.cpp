// The estimator family against estimation theory on the linear plant dT = J dW: the
// least-squares estimators (rls, kalman) find J from exciting motion, Broyden only
// learns the directions it moved in, and only dynamic Broyden is unbiased when the
// measured increment carries the target's own motion.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include <Eigen/LU>

#include "control/estimator.hpp"
#include "scene/scene.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::control {
namespace {

// The paper's J (eq. 8) as the plant; estimates start from the identity.
Mat3 plant_J() { return orifice::plant_jacobian(default_scene().orifice); }

const Vec3 kW0(0.25, 0.0, -0.30);

// A random walk of W with steps of `step` (m) in directions drawn uniformly on the
// sphere (or the xy plane), and T = J W + noise of sd `noise` per axis; returns the
// estimate after n increments.
struct Walk {
  double step = 5e-4;
  double noise = 0.0;
  bool planar = false;
  int n = 200;
  unsigned seed = 7;
};

EstimatorState run_walk(const EstimatorParams& p, const Walk& w, const Mat3& J,
                        Mat3* sum_dW_dWt = nullptr) {
  std::mt19937 rng(w.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  EstimatorState s = init_estimator(p, Mat3::Identity());
  Vec3 W = kW0;
  const auto measure = [&] { return Vec3(J * W + w.noise * Vec3(g(rng), g(rng), g(rng))); };
  estimate(p, s, W, measure());
  for (int k = 0; k < w.n; ++k) {
    Vec3 d(g(rng), g(rng), w.planar ? 0.0 : g(rng));
    W += w.step * d.normalized();
    if (sum_dW_dWt) *sum_dW_dWt += (w.step * d.normalized()) * (w.step * d.normalized()).transpose();
    estimate(p, s, W, measure());
  }
  return s;
}

TEST(Rls, ConvergesToJOnExcitingMotion) {
  for (double lambda : {1.0, 0.95}) {
    const EstimatorParams p = estimator_params(EstimatorType::rls, {{"lambda", lambda}});
    const EstimatorState s = run_walk(p, Walk{}, plant_J());
    EXPECT_LT((s.J_hat - plant_J()).norm(), 1e-3) << "lambda " << lambda;
    EXPECT_EQ(s.updates, 200);
  }
}

TEST(Rls, AveragesNoiseAwayWithoutForgetting) {
  // 2 um of noise on T against 0.5 mm steps: each increment alone is 0.6 % off, the
  // least-squares fit of 2000 is within 1e-3
  const EstimatorParams p = estimator_params(EstimatorType::rls);
  Walk w;
  w.noise = 2e-6;
  w.n = 2000;
  const EstimatorState s = run_walk(p, w, plant_J());
  EXPECT_LT((s.J_hat - plant_J()).norm(), 1e-3);
}

TEST(Kalman, ConvergesToJOnExcitingMotion) {
  const EstimatorParams p = estimator_params(EstimatorType::kalman);
  Mat3 info = Mat3::Zero();
  const EstimatorState s = run_walk(p, Walk{}, plant_J(), &info);
  EXPECT_LT((s.J_hat - plant_J()).norm(), 1e-3);
  // with Q = 0 and R = r I each row's posterior covariance is the Bayesian
  // least-squares one, (I / sigma0^2 + sum dW dW^T / r)^-1, and the rows are
  // uncorrelated
  // the defaults: R = 1e-10 I, sigma0 = 1
  const double r = 1e-10, sigma0 = 1.0;
  const Mat3 row_cov = (Mat3::Identity() / (sigma0 * sigma0) + info / r).inverse();
  const control::Mat9 Pk = control::kalman_covariance(p, s);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      const Mat3 block = Pk.block<3, 3>(3 * a, 3 * b);
      if (a == b) EXPECT_LT((block - row_cov).norm(), 1e-6 * row_cov.norm());
      else EXPECT_LT(block.norm(), 1e-6 * row_cov.norm());
    }
  }
}

TEST(Kalman, WithNoiseAndProcessNoiseStillConverges) {
  Walk w;
  w.noise = 2e-6;
  w.n = 2000;
  // an increment differences two samples
  const EstimatorParams p = estimator_params(EstimatorType::kalman, {},
                                             {{"R", 2.0 * w.noise * w.noise * Mat3::Identity()},
                                              {"Q", 1e-12 * Mat3::Identity()}});
  const EstimatorState s = run_walk(p, w, plant_J());
  EXPECT_LT((s.J_hat - plant_J()).norm(), 1e-3);
}

TEST(Kalman, RowFormEqualsTheFullCovariance) {
  // R = r I keeps P = I3 (x) P_w (kalman.cpp): the 3x3 row form must give the 9x9
  // filter's estimate and covariance. An R off isotropy by 1e-12 takes the full form;
  // the two differ by that perturbation and rounding only.
  Walk w;
  w.noise = 2e-6;
  w.n = 2000;
  Mat3 Q = 1e-12 * Mat3::Identity();
  Q(0, 1) = Q(1, 0) = 3e-13;  // any PSD Q keeps the shape
  const Mat3 R_rows = 8e-12 * Mat3::Identity();
  Mat3 R_full = R_rows;
  R_full(1, 1) *= 1.0 + 1e-12;
  const EstimatorParams rows = estimator_params(EstimatorType::kalman, {}, {{"R", R_rows}, {"Q", Q}});
  const EstimatorParams full = estimator_params(EstimatorType::kalman, {}, {{"R", R_full}, {"Q", Q}});
  ASSERT_TRUE(kalman_isotropic(R_rows));
  ASSERT_FALSE(kalman_isotropic(R_full));
  const EstimatorState a = run_walk(rows, w, plant_J()), b = run_walk(full, w, plant_J());
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_LT((a.J_hat - b.J_hat).cwiseAbs().maxCoeff(), 1e-9);
  const Mat9 Pa = kalman_covariance(rows, a), Pb = kalman_covariance(full, b);
  EXPECT_LT((Pa - Pb).cwiseAbs().maxCoeff(), 1e-9 * Pb.cwiseAbs().maxCoeff());
  EXPECT_LT((a.J_hat - plant_J()).norm(), 1e-3);
}

TEST(Kalman, AnisotropicNoiseConverges) {
  // noise 4x larger on z than on x, y: R says so, the full form weighs the rows apart
  Walk w;
  w.noise = 2e-6;
  w.n = 2000;
  const EstimatorParams p =
      estimator_params(EstimatorType::kalman, {}, {{"R", Mat3(Vec3(8e-12, 8e-12, 1.3e-10).asDiagonal())}});
  const EstimatorState s = run_walk(p, w, plant_J());
  EXPECT_LT((s.J_hat - plant_J()).norm(), 1e-3);
}

TEST(Broyden, CorrectsOnlyTheDirectionsItHasSeen) {
  // W moves in the xy plane only: J_hat's third column (what a z move would do) is
  // never corrected, bit for bit, while the first two converge to J's
  EstimatorParams p;
  p.type = EstimatorType::broyden;
  Walk w;
  w.planar = true;
  w.n = 400;
  const EstimatorState s = run_walk(p, w, plant_J());
  EXPECT_EQ(s.J_hat.col(2), Mat3::Identity().col(2));
  EXPECT_LT((s.J_hat.leftCols<2>() - plant_J().leftCols<2>()).norm(), 1e-3);
  // the plant's third column differs from the identity's, so the full error stays
  EXPECT_GT((s.J_hat - plant_J()).norm(), 0.1);
}

TEST(Fixed, KeepsJHat0) {
  const EstimatorParams p = estimator_params(EstimatorType::fixed);
  const EstimatorState s = run_walk(p, Walk{}, plant_J());
  EXPECT_EQ(s.J_hat, Mat3::Identity());
  EXPECT_EQ(s.updates, 0);
}

TEST(Family, BroydenThroughTheFamilyIsThePapersBroyden) {
  // the same increments through estimate(EstimatorParams) and estimate(BroydenParams)
  EstimatorParams p;
  p.type = EstimatorType::broyden;
  p.broyden.increment = Increment::accumulated;
  EstimatorState a = init_estimator(p, Mat3::Identity()), b = a;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1e-4);
  Vec3 W = kW0;
  for (int k = 0; k < 300; ++k) {
    W += Vec3(g(rng), g(rng), g(rng));
    const Vec3 T = plant_J() * W;
    EXPECT_EQ(estimate(p, a, W, T), estimate(p.broyden, b, W, T));
  }
  EXPECT_EQ(a.J_hat, b.J_hat);
  EXPECT_GT(a.updates, 50);
}

// An image error y = J W - x(t) (the tip against a target x moving at v), with W
// servoed after the target: dW = J^-1 v dt plus a small exciting motion. The target's
// motion enters dy, so an estimator that fits dy to dW alone sees no change of y
// along the servo direction and learns J^-1-ward nonsense there.
EstimatorState run_moving_target(const EstimatorParams& p, bool give_motion = true) {
  const Mat3 J = plant_J();
  const Vec3 v_dt(4e-4, -2e-4, 1e-4);  // m, the target's motion per control step
  const Vec3 dW_servo = J.inverse() * v_dt;
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1e-4);
  EstimatorState s = init_estimator(p, Mat3::Identity());
  Vec3 W = kW0, x = J * kW0 + Vec3(0.0, 0.01, 0.0);
  estimate(p, s, W, Vec3(J * W - x));
  for (int k = 0; k < 1000; ++k) {
    W += dW_servo + Vec3(g(rng), g(rng), g(rng));
    x += v_dt;
    // the motion term of the increment: dy/dt dt = -v dt
    estimate(p, s, W, Vec3(J * W - x), give_motion ? Vec3(-v_dt) : Vec3::Zero());
  }
  return s;
}

TEST(DynamicBroyden, UnbiasedOnAMovingTargetWhereStaticEstimatorsAreNot) {
  const double dynamic =
      (run_moving_target(estimator_params(EstimatorType::dynamic_broyden, {{"lambda", 0.99}})).J_hat - plant_J()).norm();
  const double rls = (run_moving_target(estimator_params(EstimatorType::rls, {{"lambda", 0.99}})).J_hat - plant_J()).norm();
  const double broyden = (run_moving_target(estimator_params(EstimatorType::broyden)).J_hat - plant_J()).norm();
  EXPECT_LT(dynamic, 1e-3);
  // the servo direction dominates dW, and along it dy is zero: the static fit takes
  // J's gain there to nearly nothing, an error of about |J J^-1 v| / |v| = 1
  EXPECT_GT(rls, 0.5);
  EXPECT_GT(broyden, 0.5);
  RecordProperty("J_hat_error_dynamic_broyden", std::to_string(dynamic));
  RecordProperty("J_hat_error_rls", std::to_string(rls));
  RecordProperty("J_hat_error_broyden", std::to_string(broyden));
  std::printf("|J_hat - J|_F on a moving target: dynamic_broyden %.3g, rls %.3g, broyden %.3g\n",
              dynamic, rls, broyden);
}

TEST(DynamicBroyden, FitsAnUnobservedMotionTermAsADrift) {
  // an eye-in-hand image: the motion term is not given; with drift the estimator fits
  // it beside J (dt = 1 ms a step), the static ones stay biased
  EstimatorParams p = estimator_params(EstimatorType::dynamic_broyden, {{"lambda", 0.99}});
  p.dt = 1e-3;
  p.drift = true;
  const EstimatorState d = run_moving_target(p, false);
  const double dynamic = (d.J_hat - plant_J()).norm();
  EstimatorParams b = estimator_params(EstimatorType::broyden);
  b.drift = true;
  const double broyden = (run_moving_target(b, false).J_hat - plant_J()).norm();
  std::printf("|J_hat - J|_F, motion not given: dynamic_broyden %.3g (drift %.3g m/s, true %.3g), broyden %.3g\n",
              dynamic, drift_rate(d).norm(), Vec3(4e-4, -2e-4, 1e-4).norm() / 1e-3, broyden);
  EXPECT_LT(dynamic, 1e-3);
  EXPECT_LT((drift_rate(d) + Vec3(4e-4, -2e-4, 1e-4) / 1e-3).norm(), 1e-3 * Vec3(4e-4, -2e-4, 1e-4).norm() / 1e-3);
  EXPECT_GT(broyden, 0.5);
}

}  // namespace
}  // namespace keyhole::control

namespace keyhole::control {
namespace {

TEST(EstimatorTable, EachRowIsItsKindInTheListsOrder) {
  // estimators.def gives the enum, the names and the table: the three agree, each
  // kind's keys are unique and fit the slots, and every default lies in its range
  const auto kinds = estimator_kinds();
  ASSERT_EQ(kinds.size(), std::size(kEstimatorNames));
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    const EstimatorKind& k = *kinds[i];
    EXPECT_EQ(static_cast<std::size_t>(k.type), i);
    EXPECT_STREQ(k.name, kEstimatorNames[i]);
    EXPECT_STREQ(to_string(k.type), k.name);
    EXPECT_LE(param_slot(k.params, k.params.size()), static_cast<int>(kMaxParamSlots)) << k.name;
    for (std::size_t a = 0; a < k.params.size(); ++a) {
      const ParamSpec& p = k.params[a];
      EXPECT_EQ(param_index(k.params, p.key), static_cast<int>(a)) << k.name << "." << p.key << " twice";
      if (p.type == ParamType::number) {
        EXPECT_TRUE(p.lo_open ? p.def[0] > p.lo : p.def[0] >= p.lo) << k.name << "." << p.key;
        EXPECT_LE(p.def[0], p.hi) << k.name << "." << p.key;
      }
    }
    // a kind with keys of another's has the same keys (the reference gives one row)
    for (const EstimatorKind* o : kinds)
      for (const ParamSpec& p : k.params) {
        const int j = param_index(o->params, p.key);
        if (j >= 0) {
          EXPECT_EQ(&o->params[static_cast<std::size_t>(j)], &p) << k.name << " and " << o->name;
        }
      }
  }
}

TEST(EstimatorTable, AScenesValuesReachTheKind) {
  // a value set in the scene's slots changes the update (rls with strong forgetting
  // against none), and values written for another kind's keys are not read
  EstimatorConfig e = estimator_config(EstimatorType::rls);
  EXPECT_EQ(param_number(e.values, estimator_kind(EstimatorType::rls).params, "lambda"), 1.0);
  const EstimatorParams none = make_estimator(BroydenConfig{}, e);
  set_param(e.values, estimator_kind(EstimatorType::rls).params, "lambda", 0.5);
  const EstimatorParams strong = make_estimator(BroydenConfig{}, e);
  EstimatorState a = init_estimator(none, Mat3::Identity()), b = init_estimator(strong, Mat3::Identity());
  const Mat3 J = 2.0 * Mat3::Identity();
  for (int k = 0; k < 6; ++k) {
    const Vec3 W = 1e-3 * Vec3(k % 3 == 0, k % 3 == 1, k % 3 == 2) * (k + 1);
    estimate(none, a, W, J * W);
    estimate(strong, b, W, J * W);
  }
  EXPECT_NE(a.J_hat, b.J_hat);
  EstimatorConfig k = estimator_config(EstimatorType::kalman);
  k.type = EstimatorType::rls;  // kalman's values under rls: rls's defaults instead
  const EstimatorParams from_kalman = make_estimator(BroydenConfig{}, k);
  EstimatorState c = init_estimator(from_kalman, Mat3::Identity());
  for (int n = 0; n < 6; ++n) {
    const Vec3 W = 1e-3 * Vec3(n % 3 == 0, n % 3 == 1, n % 3 == 2) * (n + 1);
    estimate(from_kalman, c, W, J * W);
  }
  EXPECT_EQ(c.J_hat, a.J_hat);
}

}  // namespace
}  // namespace keyhole::control
