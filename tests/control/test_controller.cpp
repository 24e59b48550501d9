// Controllers and estimator against hand-computed numbers and their defining
// identities (eqs. 3, 5, 6, 12-14).
#include <gtest/gtest.h>

#include <random>

#include <Eigen/Geometry>

#include "control/controller.hpp"
#include "control/linalg.hpp"

namespace keyhole::control {
namespace {

TEST(Broyden, OneUpdateEqualsEquation12ByHand) {
  // J = I, dW = (1, 2, 0) mm, dT = (-0.5, 2, 0) mm, alpha = 0.5:
  // dT - J dW = (-1.5, 0, 0) mm, |dW|^2 = 5 mm^2, so row 0 gains
  // 0.5 * (-1.5 / 5) * (1, 2, 0) = (-0.15, -0.3, 0).
  const Mat3 J = Mat3::Identity();
  const Vec3 dW(1e-3, 2e-3, 0.0), dT(-0.5e-3, 2e-3, 0.0);
  const Mat3 next = broyden_update(J, dW, dT, 0.5);
  Mat3 expected;
  expected << 0.85, -0.3, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0;
  EXPECT_LT((next - expected).norm(), 1e-12);
}

TEST(Broyden, AlphaOneSatisfiesTheSecantCondition) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    Mat3 J;
    Vec3 dW, dT;
    for (int i = 0; i < 9; ++i) J(i / 3, i % 3) = n(rng);
    for (int i = 0; i < 3; ++i) {
      dW[i] = 1e-3 * n(rng);
      dT[i] = 1e-3 * n(rng);
    }
    const Mat3 next = broyden_update(J, dW, dT, 1.0);
    EXPECT_LT((next * dW - dT).norm(), 1e-15);
    // and the update is rank one along dW: directions orthogonal to dW keep J
    const Vec3 v = dW.unitOrthogonal();
    EXPECT_LT(((next - J) * v).norm(), 1e-12);
  }
}

TEST(Broyden, NothingChangesBelowREps) {
  BroydenParams p;  // alpha 0.5, r_eps 0.1 mm, consecutive
  EstimatorState s;
  s.J_hat = Mat3::Identity();
  EXPECT_EQ(estimate(p, s, Vec3::Zero(), Vec3::Zero()), EstimateResult::primed);
  // 0.09 mm: below the threshold, J_hat and the counter stay
  EXPECT_EQ(estimate(p, s, Vec3(0.09e-3, 0, 0), Vec3(-0.045e-3, 0, 0)),
            EstimateResult::below_threshold);
  EXPECT_EQ(s.J_hat, Mat3::Identity());
  EXPECT_EQ(s.updates, 0);
  // consecutive: the reference moved, so another 0.09 mm is still below
  EXPECT_EQ(estimate(p, s, Vec3(0.18e-3, 0, 0), Vec3(-0.09e-3, 0, 0)),
            EstimateResult::below_threshold);
  EXPECT_EQ(s.updates, 0);
  // a step above r_eps updates
  EXPECT_EQ(estimate(p, s, Vec3(0.38e-3, 0, 0), Vec3(-0.19e-3, 0, 0)), EstimateResult::updated);
  EXPECT_EQ(s.updates, 1);
}

TEST(Broyden, AccumulatedIncrementsCatchSlowMotion) {
  BroydenParams p;
  p.increment = Increment::accumulated;
  EstimatorState s;
  s.J_hat = Mat3::Identity();
  estimate(p, s, Vec3::Zero(), Vec3::Zero());
  // two slow steps of 0.06 mm: the second sees dW = 0.12 mm from the reference
  EXPECT_EQ(estimate(p, s, Vec3(0.06e-3, 0, 0), Vec3(-0.03e-3, 0, 0)),
            EstimateResult::below_threshold);
  EXPECT_EQ(estimate(p, s, Vec3(0.12e-3, 0, 0), Vec3(-0.06e-3, 0, 0)), EstimateResult::updated);
  // eq. 12 with dW = 0.12 mm, dT = -0.06 mm on x: J_xx = 1 + 0.5 (-0.5 - 1) = 0.25
  EXPECT_NEAR(s.J_hat(0, 0), 0.25, 1e-12);
  EXPECT_EQ(s.updates, 1);
  EXPECT_EQ(s.W_ref, Vec3(0.12e-3, 0, 0));
}

TEST(Broyden, RefusesANonFiniteUpdate) {
  BroydenParams p;
  EstimatorState s;
  s.J_hat = Mat3::Identity();
  estimate(p, s, Vec3::Zero(), Vec3::Zero());
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(estimate(p, s, Vec3(1e-3, 0, 0), Vec3(inf, 0, 0)), EstimateResult::rejected);
  EXPECT_EQ(s.J_hat, Mat3::Identity());
}

TEST(Linalg, HadamardRatio) {
  EXPECT_NEAR(hadamard_ratio(Mat3::Identity()), 1.0, 1e-15);
  Mat3 j;
  j << -0.5, 0, 0, 0, 1, 0, 0, 0, -0.5;
  EXPECT_NEAR(hadamard_ratio(j), 1.0, 1e-15);
  EXPECT_NEAR(hadamard_ratio(1e-6 * j), 1.0, 1e-12);  // scale-free
  j << 1, 0, 0, 0, 1, 0, 0, 0, 0;
  EXPECT_EQ(hadamard_ratio(j), 0.0);
  j << 1, 2, 3, 2, 4, 6.000001, 0, 0, 1;
  EXPECT_LT(hadamard_ratio(j), kSingularRatio);
}

TEST(Linalg, GuardedSolveIsExactWhenWellConditioned) {
  Mat3 m;
  m << -0.642, -0.191, 0.0089, 0, 1, 0, -0.0629, 0.0773, -0.538;  // the paper's eq. 15
  const Vec3 b(0.01, -0.002, 0.003);
  const SolveResult r = guarded_solve(m, b);
  EXPECT_EQ(r.kind, SolveKind::exact);
  EXPECT_LT((m * r.x - b).norm(), 1e-16);
}

TEST(Linalg, GuardedSolveDampsASingularMatrix) {
  Mat3 m;
  m << 1, 0, 0, 0, 1, 0, 0, 0, 0;
  const SolveResult r = guarded_solve(m, Vec3(1, 1, 1));
  EXPECT_EQ(r.kind, SolveKind::damped);
  ASSERT_TRUE(r.x.allFinite());
  // damped least squares: x = m^T (m m^T + l^2 I)^-1 b, l = 1e-2 |m|
  const double l2 = 1e-4 * 2.0;
  EXPECT_NEAR(r.x[0], 1.0 / (1.0 + l2), 1e-12);
  EXPECT_NEAR(r.x[1], 1.0 / (1.0 + l2), 1e-12);
  EXPECT_EQ(r.x[2], 0.0);
  // the zero matrix gives a zero command, not a NaN
  const SolveResult z = guarded_solve(Mat3::Zero(), Vec3(1, 1, 1));
  EXPECT_TRUE(z.x.allFinite());
  EXPECT_EQ(z.x, Vec3::Zero());
}

ControllerParams gains(ControllerType t) {
  ControllerParams p;
  p.type = t;
  p.kp = 60.0;
  p.ki = 20.0;
  p.kd = 30.0;
  p.dt = 2e-3;
  return p;
}

TEST(Controller, WristLawTargetIsEquation5) {
  Mat3 jh;
  jh << -1, 0, 0, 0, 1, 0, 0, 0, -1;
  const Vec3 W0(0.25, 0, -0.3), T0(0.25, 0.3, -0.3), dT(0.01, 0, 0);
  const ControllerState s = init_controller(gains(ControllerType::wrist), jh, W0, T0, dT, Vec3::Zero());
  EXPECT_LT((s.W_d - (W0 + Vec3(-0.01, 0, 0))).norm(), 1e-15);
  EXPECT_LT((s.T_d - (T0 + dT)).norm(), 1e-15);
}

TEST(Controller, PIAtTheWristIntegratesAndDamps) {
  const ControllerParams p = gains(ControllerType::wrist);
  ControllerState s;
  s.W_d = Vec3(0.01, 0, 0);
  Command c;
  for (int k = 0; k < 10; ++k) c = control_locked(p, s, Vec3::Zero(), Vec3(0.001, 0, 0));
  // integral of a constant 10 mm error over 10 steps of 2 ms
  EXPECT_NEAR(s.integral.x(), 10 * 2e-3 * 0.01, 1e-15);
  EXPECT_NEAR(c.f.x(), 60.0 * 0.01 + 20.0 * 2e-4 - 30.0 * 0.001, 1e-12);
}

TEST(Controller, TipLawEqualsWristLawOnALinearPlantWithTheTrueJacobian) {
  // T = T0 + J (W - W0) and J_hat = J: J_hat^-1 (T_d - T) = W_d - W at every W,
  // so the two laws command the same force (paper Fig. 7)
  Mat3 J;
  J << -0.5, 0, 0, 0, 1, 0, 0, 0, -0.5;
  const Vec3 W0(0.25, 0, -0.3), T0(0.25, 0.3, -0.3), dT(0.01, 0, 0);
  ControllerState sw = init_controller(gains(ControllerType::wrist), J, W0, T0, dT, Vec3::Zero());
  ControllerState st = init_controller(gains(ControllerType::tip), J, W0, T0, dT, Vec3::Zero());
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 0.01);
  for (int k = 0; k < 50; ++k) {
    const Vec3 W = W0 + Vec3(n(rng), n(rng), n(rng));
    const Vec3 Wdot(n(rng), n(rng), n(rng));
    const Vec3 T = T0 + J * (W - W0);
    const Command a = control_adjust(gains(ControllerType::wrist), sw, W, Wdot, T);
    const Command b = control_adjust(gains(ControllerType::tip), st, W, Wdot, T);
    EXPECT_LT((a.f - b.f).norm(), 1e-12);
  }
}

TEST(Controller, TipLawNeverInvertsASingularEstimate) {
  Mat3 J;
  J << 0, 0, 0, 0, 1, 0, 0, 0, -0.5;  // J_hat_xx crossed zero
  ControllerState s = init_controller(gains(ControllerType::tip), J, Vec3::Zero(), Vec3::Zero(),
                                      Vec3(0.01, 0, 0), Vec3::Zero());
  const Command c = control_adjust(gains(ControllerType::tip), s, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  EXPECT_EQ(c.solve, SolveKind::damped);
  EXPECT_TRUE(c.f.allFinite());
  EXPECT_LT(c.f.norm(), 1e3);
}

}  // namespace
}  // namespace keyhole::control
