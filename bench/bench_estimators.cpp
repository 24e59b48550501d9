// One iteration of each estimator of the family (the gate of eq. 14 passed, the
// update taken), beside a naive twin: the same arithmetic with every quantity a
// dynamic-size MatrixXd / VectorXd and a general inverse, as a first implementation
// would write it. Each benchmark first checks over 2000 iterations that its twin
// computes the same J_hat (to 1e-9: the two round differently), and fails (so the
// smoke test fails) when it does not.
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "control/estimator.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::bench {
namespace {

using control::EstimateResult;
using control::EstimatorParams;
using control::EstimatorState;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr std::size_t kMask = 255;

// A walk of W in 0.5 mm steps and T = J W with 1 um of noise: every increment passes
// r_eps, and the noise keeps the estimators correcting.
struct Walk {
  std::vector<Vec3> W, T;
  std::vector<VectorXd> nW, nT;
};

const Walk& walk() {
  static const Walk w = [] {
    Walk w;
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 1.0);
    const Mat3 J = orifice::plant_jacobian(default_scene().orifice);
    Vec3 W(0.25, 0.0, -0.30);
    for (std::size_t k = 0; k <= kMask; ++k) {
      W += 5e-4 * Vec3(g(rng), g(rng), g(rng)).normalized();
      w.W.push_back(W);
      w.T.push_back(J * W + 1e-6 * Vec3(g(rng), g(rng), g(rng)));
      w.nW.push_back(VectorXd(w.W.back()));
      w.nT.push_back(VectorXd(w.T.back()));
    }
    return w;
  }();
  return w;
}

// the settings both twins run with: lambda 0.98, Q = 1e-10 I, R = 2e-12 I where the
// kind has them, the defaults otherwise (p0 1e10, sigma0 1)
struct NaiveParams {
  EstimatorType type;
  control::BroydenParams broyden;
  double lambda = 0.98, p0 = 1e10, sigma0 = 1.0;
  Mat3 Q = 1e-10 * Mat3::Identity(), R = 2e-12 * Mat3::Identity();
};

NaiveParams naive_params(EstimatorType type) {
  NaiveParams n;
  n.type = type;
  return n;
}

EstimatorParams params(EstimatorType type) {
  const NaiveParams n = naive_params(type);
  switch (type) {
    case EstimatorType::rls:
    case EstimatorType::dynamic_broyden: return control::estimator_params(type, {{"lambda", n.lambda}, {"p0", n.p0}});
    case EstimatorType::kalman:
      return control::estimator_params(type, {{"sigma0", n.sigma0}}, {{"Q", n.Q}, {"R", n.R}});
    default: return control::estimator_params(type);
  }
}

// ---- the naive twin ------------------------------------------------------------------

struct NaiveState {
  MatrixXd J, P, Pk;
  VectorXd W_ref, T_ref;
  bool primed = false;
};

NaiveState naive_init(const NaiveParams& p) {
  NaiveState s;
  s.J = MatrixXd::Identity(3, 3);
  s.P = p.p0 * MatrixXd::Identity(3, 3);
  s.Pk = p.sigma0 * p.sigma0 * MatrixXd::Identity(9, 9);
  return s;
}

[[gnu::noinline]] bool naive_update(const NaiveParams& p, NaiveState& s, const VectorXd& dW,
                                    const VectorXd& dT) {
  switch (p.type) {
    case EstimatorType::broyden: {
      const MatrixXd next = s.J + (p.broyden.alpha / dW.squaredNorm()) * (dT - s.J * dW) * dW.transpose();
      if (!next.allFinite()) return false;
      s.J = next;
      return true;
    }
    case EstimatorType::rls:
    case EstimatorType::dynamic_broyden: {  // no target motion here: the same numbers
      const VectorXd Pd = s.P * dW;
      const double den = p.lambda + dW.dot(Pd);
      const VectorXd k = Pd / den;
      const MatrixXd J = s.J + (dT - s.J * dW) * k.transpose();
      MatrixXd P = s.P - (Pd * Pd.transpose()) / den;
      if (p.lambda < 1.0) {
        P /= p.lambda;
        if (P.trace() > 3.0 * p.p0) P *= 3.0 * p.p0 / P.trace();
      }
      if (!J.allFinite() || !P.allFinite()) return false;
      s.J = J;
      s.P = P;
      return true;
    }
    case EstimatorType::kalman: {
      MatrixXd H = MatrixXd::Zero(3, 9);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) H(r, 3 * r + c) = dW(c);
      const MatrixXd PHt = s.Pk * H.transpose();
      const MatrixXd S = H * PHt + MatrixXd(p.R);
      const MatrixXd K = PHt * S.inverse();
      const VectorXd dx = K * (dT - s.J * dW);
      MatrixXd J = s.J;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) J(r, c) += dx(3 * r + c);
      MatrixXd P = s.Pk - K * PHt.transpose();
      for (int r = 0; r < 3; ++r) P.block(3 * r, 3 * r, 3, 3) += MatrixXd(p.Q);
      if (!J.allFinite() || !P.allFinite()) return false;
      s.J = J;
      s.Pk = P;
      return true;
    }
    case EstimatorType::fixed: return false;
  }
  return false;
}

// consecutive increments, as in the paper's scenes
[[gnu::noinline]] EstimateResult naive_estimate(const NaiveParams& p, NaiveState& s,
                                                const VectorXd& W, const VectorXd& T) {
  if (!s.primed) {
    s.W_ref = W;
    s.T_ref = T;
    s.primed = true;
    return EstimateResult::primed;
  }
  const VectorXd dW = W - s.W_ref, dT = T - s.T_ref;
  EstimateResult r = EstimateResult::below_threshold;
  if (dW.norm() > p.broyden.r_eps && dW.squaredNorm() > 0.0)
    r = naive_update(p, s, dW, dT) ? EstimateResult::updated : EstimateResult::rejected;
  s.W_ref = W;
  s.T_ref = T;
  return r;
}

// ---- the benchmarks ------------------------------------------------------------------

bool agree(benchmark::State& state, EstimatorType type) {
  const Walk& w = walk();
  const EstimatorParams p = params(type);
  const NaiveParams np = naive_params(type);
  EstimatorState s = control::init_estimator(p, Mat3::Identity());
  NaiveState ns = naive_init(np);
  for (std::size_t i = 0; i < 2000; ++i) {
    const std::size_t k = i & kMask;
    const EstimateResult r = control::estimate(p, s, w.W[k], w.T[k]);
    const EstimateResult nr = naive_estimate(np, ns, w.nW[k], w.nT[k]);
    const double d = (s.J_hat - ns.J).cwiseAbs().maxCoeff();
    if (r != nr || !(d <= 1e-9)) {
      char why[96];
      std::snprintf(why, sizeof why, "the naive twin differs by %.3g at iteration %zu", d, i);
      fail(state, why);
      return false;
    }
  }
  return true;
}

void estimator_real(benchmark::State& state, EstimatorType type) {
  if (!agree(state, type)) return;
  const Walk& w = walk();
  const EstimatorParams p = params(type);
  EstimatorState s = control::init_estimator(p, Mat3::Identity());
  control::estimate(p, s, w.W[kMask], w.T[kMask]);  // prime
  std::size_t i = 0;
  bool updated = true;
  for (auto _ : state) {
    const std::size_t k = i++ & kMask;
    const EstimateResult r = control::estimate(p, s, w.W[k], w.T[k]);
    updated &= r == EstimateResult::updated;
    benchmark::DoNotOptimize(s.J_hat);
    benchmark::ClobberMemory();
  }
  if (!updated || !s.J_hat.allFinite()) fail(state, "an iteration did not update");
}

void estimator_naive(benchmark::State& state, EstimatorType type) {
  if (!agree(state, type)) return;
  const Walk& w = walk();
  const NaiveParams p = naive_params(type);
  NaiveState s = naive_init(p);
  naive_estimate(p, s, w.nW[kMask], w.nT[kMask]);
  std::size_t i = 0;
  bool updated = true;
  for (auto _ : state) {
    const std::size_t k = i++ & kMask;
    const EstimateResult r = naive_estimate(p, s, w.nW[k], w.nT[k]);
    updated &= r == EstimateResult::updated;
    benchmark::DoNotOptimize(s.J.data());
    benchmark::ClobberMemory();
  }
  if (!updated || !s.J.allFinite()) fail(state, "an iteration did not update");
}

void BM_estimate_broyden(benchmark::State& st) { estimator_real(st, EstimatorType::broyden); }
void BM_estimate_broyden_naive(benchmark::State& st) { estimator_naive(st, EstimatorType::broyden); }
void BM_estimate_rls(benchmark::State& st) { estimator_real(st, EstimatorType::rls); }
void BM_estimate_rls_naive(benchmark::State& st) { estimator_naive(st, EstimatorType::rls); }
void BM_estimate_kalman(benchmark::State& st) { estimator_real(st, EstimatorType::kalman); }
void BM_estimate_kalman_naive(benchmark::State& st) { estimator_naive(st, EstimatorType::kalman); }
void BM_estimate_dynamic_broyden(benchmark::State& st) { estimator_real(st, EstimatorType::dynamic_broyden); }
void BM_estimate_dynamic_broyden_naive(benchmark::State& st) {
  estimator_naive(st, EstimatorType::dynamic_broyden);
}

}  // namespace

BENCHMARK(BM_estimate_broyden);
BENCHMARK(BM_estimate_broyden_naive);
BENCHMARK(BM_estimate_rls);
BENCHMARK(BM_estimate_rls_naive);
BENCHMARK(BM_estimate_kalman);
BENCHMARK(BM_estimate_kalman_naive);
BENCHMARK(BM_estimate_dynamic_broyden);
BENCHMARK(BM_estimate_dynamic_broyden_naive);

}  // namespace keyhole::bench
