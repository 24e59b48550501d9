// Control step of each controller, the Broyden update and the guarded 3x3 solve
//, each beside a naive version of the same arithmetic in dynamic-size
// Eigen, the way a straightforward first implementation would write it.
//
// The naive versions must compute the same numbers: main() checks that before any
// benchmark runs and exits non-zero when they disagree (so the smoke test fails).
// This file also holds keyhole_bench's main().
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "control/controller.hpp"
#include "control/linalg.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::bench {

std::atomic<bool> g_failed{false};  // a benchmark hit the wrong branch (bench_sim too)

void fail(benchmark::State& state, const std::string& why) {
  g_failed = true;
  state.SkipWithError(why.c_str());
}

namespace {

using control::BroydenParams;
using control::Command;
using control::ControllerParams;
using control::ControllerState;
using control::EstimateResult;
using control::SolveKind;
using control::SolveResult;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// ---------------------------------------------------------------------------------
// The naive implementation: the same equations, every quantity a MatrixXd/VectorXd,
// the 3x3 solve through a general inverse / LU. noinline, as the real functions live
// in another translation unit (no LTO), so neither side is inlined into the loop.

struct NaiveSolve {
  VectorXd x;
  SolveKind kind;
};

[[gnu::noinline]] NaiveSolve naive_guarded_solve(const MatrixXd& m, const VectorXd& b) {
  const double det = m.determinant();
  const double rows = m.row(0).norm() * m.row(1).norm() * m.row(2).norm();
  if (rows > 0.0 && std::abs(det) >= control::kSingularRatio * rows) {
    return {m.inverse() * b, SolveKind::exact};
  }
  const double scale = m.norm();
  const double lambda = 1e-2 * (scale > 0.0 ? scale : 1.0);
  const MatrixXd a = m * m.transpose() + lambda * lambda * MatrixXd::Identity(3, 3);
  const VectorXd y = a.lu().solve(b);
  return {m.transpose() * y, SolveKind::damped};
}

[[gnu::noinline]] MatrixXd naive_broyden_update(const MatrixXd& J, const VectorXd& dW,
                                                const VectorXd& dT, double alpha) {
  const VectorXd r = dT - J * dW;
  const MatrixXd outer = r * dW.transpose();
  return J + (alpha / dW.squaredNorm()) * outer;
}

struct NaiveState {
  VectorXd integral = VectorXd::Zero(3);
  VectorXd W_d = VectorXd::Zero(3);
  VectorXd T_d = VectorXd::Zero(3);
  MatrixXd J_hat = MatrixXd::Identity(3, 3);
  VectorXd W_ref = VectorXd::Zero(3);
  VectorXd T_ref = VectorXd::Zero(3);
  bool primed = false;
  std::int64_t updates = 0;
};

struct NaiveCommand {
  VectorXd f;
  VectorXd eps_W;
  SolveKind solve = SolveKind::exact;
};

[[gnu::noinline]] EstimateResult naive_estimate(const BroydenParams& p, NaiveState& s,
                                                const VectorXd& W, const VectorXd& T) {
  if (!s.primed) {
    s.W_ref = W;
    s.T_ref = T;
    s.primed = true;
    return EstimateResult::primed;
  }
  const VectorXd dW = W - s.W_ref;
  const VectorXd dT = T - s.T_ref;
  EstimateResult r = EstimateResult::below_threshold;
  if (dW.norm() > p.r_eps && dW.squaredNorm() > 0.0) {
    const MatrixXd next = naive_broyden_update(s.J_hat, dW, dT, p.alpha);
    if (next.allFinite()) {
      s.J_hat = next;
      ++s.updates;
      r = EstimateResult::updated;
    } else {
      r = EstimateResult::rejected;
    }
  }
  if (p.increment == Increment::consecutive || r != EstimateResult::below_threshold) {
    s.W_ref = W;
    s.T_ref = T;
  }
  return r;
}

NaiveCommand naive_pi(const ControllerParams& p, NaiveState& s, const VectorXd& eps_W,
                      const VectorXd& Wdot) {
  s.integral += eps_W * p.dt;
  NaiveCommand c;
  c.eps_W = eps_W;
  c.f = p.kp * eps_W + p.ki * s.integral - p.kd * Wdot;
  return c;
}

[[gnu::noinline]] NaiveCommand naive_control_adjust(const ControllerParams& p, NaiveState& s,
                                                    const VectorXd& W, const VectorXd& Wdot,
                                                    const VectorXd& T) {
  if (p.type == ControllerType::wrist) return naive_pi(p, s, s.W_d - W, Wdot);
  const NaiveSolve r = naive_guarded_solve(s.J_hat, s.T_d - T);
  NaiveCommand c = naive_pi(p, s, r.x, Wdot);
  c.solve = r.kind;
  return c;
}

// ---------------------------------------------------------------------------------
// Inputs: fig07's plant T = T0 + J (W - W0), J = diag(-0.5, 1, -0.5), the wrist moving
// on a closed loop so consecutive samples differ by a known step and the sequence
// wraps seamlessly (index & (n - 1)).

const Vec3 kW0(0.25, 0.0, -0.30);
const Vec3 kT0(0.25, 0.30, -0.30);

// the scene defaults, which are the paper's scenes: J of eq. 8, kp 60, ki 20, kd 30,
// Broyden alpha 0.5, r_eps 0.1 mm, consecutive; 500 Hz control
Mat3 plant_J() { return orifice::plant_jacobian(default_scene().orifice); }

ControllerParams params(ControllerType type) {
  ControllerConfig c = default_scene().controller;
  c.type = type;
  return control::make_params(c, 0.002);
}

struct Inputs {
  std::vector<Vec3> W, Wdot, T;
  std::vector<VectorXd> nW, nWdot, nT;  // the same, dynamic-size
  std::size_t mask = 0;
};

// n samples (a power of two) on a loop of the given radius: the step between
// consecutive samples is about 2 pi radius / n.
Inputs make_inputs(std::size_t n, double radius) {
  Inputs in;
  in.mask = n - 1;
  const Mat3 J = plant_J();
  for (std::size_t k = 0; k < n; ++k) {
    const double th = 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n);
    const Vec3 d(radius * std::cos(th), 0.3 * radius * std::sin(3.0 * th), radius * std::sin(th));
    const Vec3 W = kW0 + d;
    const Vec3 Wdot = Vec3(-std::sin(th), std::cos(3.0 * th), std::cos(th)) * 1e-2;
    // a small non-linearity so J_hat keeps moving
    const Vec3 T = kT0 + J * d + Vec3(0.0, 0.0, 2.0 * d.x() * d.z());
    in.W.push_back(W);
    in.Wdot.push_back(Wdot);
    in.T.push_back(T);
    in.nW.push_back(VectorXd(W));
    in.nWdot.push_back(VectorXd(Wdot));
    in.nT.push_back(VectorXd(T));
  }
  return in;
}

// |dW| = 2 pi 10 mm / 256 ~ 0.25 mm > r_eps: every estimate updates
const Inputs& inputs_update() {
  static const Inputs in = make_inputs(256, 0.010);
  return in;
}
// |dW| = 2 pi 1 mm / 1024 ~ 6 um < r_eps: no estimate updates
const Inputs& inputs_small() {
  static const Inputs in = make_inputs(1024, 0.001);
  return in;
}

const Vec3 kDeltaT(0.010, 0.0, 0.0);

ControllerState real_state(const ControllerParams& p) {
  return control::init_controller(p, plant_J(), kW0, kT0, kDeltaT, Vec3::Zero());
}

NaiveState naive_state(const ControllerParams& p) {
  const ControllerState r = real_state(p);  // same targets, same eq. 5
  NaiveState s;
  s.integral = r.integral;
  s.W_d = r.W_d;
  s.T_d = r.T_d;
  s.J_hat = r.est.J_hat;
  return s;
}

// Matrices and right-hand sides for the guarded solve: well conditioned (exact
// branch) or near singular (damped branch), all slightly different.
struct SolveInputs {
  std::vector<Mat3> m;
  std::vector<Vec3> b;
  std::vector<MatrixXd> nm;
  std::vector<VectorXd> nb;
  std::size_t mask = 0;
};

SolveInputs make_solve_inputs(bool singular) {
  constexpr std::size_t n = 64;
  SolveInputs in;
  in.mask = n - 1;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / n;
    Mat3 m = plant_J();
    m(0, 1) = 0.1 * std::sin(7.0 * t);
    m(1, 2) = 0.1 * std::cos(5.0 * t);
    m(2, 0) = 0.05 * std::sin(3.0 * t);
    if (singular) m.row(2) = 0.7 * m.row(0) - 0.2 * m.row(1) + 1e-5 * Vec3(1, t, -t).transpose();
    const Vec3 b(0.01 * std::cos(9.0 * t), 0.005 * std::sin(4.0 * t), -0.003 + 0.001 * t);
    in.m.push_back(m);
    in.b.push_back(b);
    in.nm.push_back(MatrixXd(m));
    in.nb.push_back(VectorXd(b));
  }
  return in;
}

const SolveInputs& solve_inputs(bool singular) {
  static const SolveInputs exact = make_solve_inputs(false);
  static const SolveInputs damped = make_solve_inputs(true);
  return singular ? damped : exact;
}

// Broyden inputs: consistent with a fixed J, so the feedback J -> update(J) stays bounded.
struct BroydenInputs {
  std::vector<Vec3> dW, dT;
  std::vector<VectorXd> ndW, ndT;
  std::size_t mask = 0;
};

const BroydenInputs& broyden_inputs() {
  static const BroydenInputs in = [] {
    const Inputs& u = inputs_update();
    BroydenInputs b;
    b.mask = u.mask;
    const std::size_t n = u.W.size();
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t j = (k + 1) & u.mask;
      b.dW.push_back(u.W[j] - u.W[k]);
      b.dT.push_back(u.T[j] - u.T[k]);
      b.ndW.push_back(VectorXd(b.dW.back()));
      b.ndT.push_back(VectorXd(b.dT.back()));
    }
    return b;
  }();
  return in;
}

// ---------------------------------------------------------------------------------
// Self check: real and naive agree to 1e-12 over a run of control steps.

double diff(const Vec3& a, const VectorXd& b) { return (a - b).cwiseAbs().maxCoeff(); }
double diff(const Mat3& a, const MatrixXd& b) { return (a - b).cwiseAbs().maxCoeff(); }

bool check_controller(const char* name, ControllerType type, bool adaptive, const Inputs& in,
                      EstimateResult expected, double& worst) {
  const ControllerParams p = params(type);
  ControllerState s = real_state(p);
  NaiveState ns = naive_state(p);
  bool ok = true;
  for (std::size_t i = 0; i < 2000; ++i) {
    const std::size_t k = i & in.mask;
    if (adaptive) {
      const EstimateResult r = control::estimate(p.estimator, s.est, in.W[k], in.T[k]);
      const EstimateResult nr = naive_estimate(p.estimator.broyden, ns, in.nW[k], in.nT[k]);
      if (r != nr || (i > 0 && r != expected)) {
        std::fprintf(stderr, "self check %s: estimate branch differs at step %zu\n", name, i);
        ok = false;
        break;
      }
    }
    const Command c = control::control_adjust(p, s, in.W[k], in.Wdot[k], in.T[k]);
    const NaiveCommand nc = naive_control_adjust(p, ns, in.nW[k], in.nWdot[k], in.nT[k]);
    const double d = std::max({diff(c.f, nc.f), diff(c.eps_W, nc.eps_W),
                               diff(s.est.J_hat, ns.J_hat), diff(s.integral, ns.integral)});
    worst = std::max(worst, d);
    if (!(d <= 1e-12) || c.solve != nc.solve) {
      std::fprintf(stderr, "self check %s: real and naive differ by %.3g at step %zu\n", name, d,
                   i);
      ok = false;
      break;
    }
  }
  return ok;
}

}  // namespace

bool naive_agrees() {
  bool ok = true;
  double worst = 0.0;
  ok &= check_controller("wrist", ControllerType::wrist, false, inputs_update(),
                         EstimateResult::updated, worst);
  ok &= check_controller("tip", ControllerType::tip, false, inputs_update(),
                         EstimateResult::updated, worst);
  ok &= check_controller("adaptive_update", ControllerType::adaptive, true, inputs_update(),
                         EstimateResult::updated, worst);
  ok &= check_controller("adaptive_below_r_eps", ControllerType::adaptive, true, inputs_small(),
                         EstimateResult::below_threshold, worst);
  for (bool singular : {false, true}) {
    const SolveInputs& in = solve_inputs(singular);
    for (std::size_t k = 0; k <= in.mask; ++k) {
      const SolveResult r = control::guarded_solve(in.m[k], in.b[k]);
      const NaiveSolve nr = naive_guarded_solve(in.nm[k], in.nb[k]);
      const double d = diff(r.x, nr.x);
      worst = std::max(worst, d);
      const SolveKind want = singular ? SolveKind::damped : SolveKind::exact;
      if (!(d <= 1e-12) || r.kind != nr.kind || r.kind != want) {
        std::fprintf(stderr, "self check guarded_solve (%s): differ by %.3g at %zu\n",
                     singular ? "damped" : "exact", d, k);
        ok = false;
        break;
      }
    }
  }
  {
    const BroydenInputs& in = broyden_inputs();
    Mat3 J = Mat3::Identity();
    MatrixXd nJ = MatrixXd::Identity(3, 3);
    for (std::size_t i = 0; i < 2000; ++i) {
      const std::size_t k = i & in.mask;
      J = control::broyden_update(J, in.dW[k], in.dT[k], 0.5);
      nJ = naive_broyden_update(nJ, in.ndW[k], in.ndT[k], 0.5);
      const double d = diff(J, nJ);
      worst = std::max(worst, d);
      if (!(d <= 1e-12)) {
        std::fprintf(stderr, "self check broyden_update: differ by %.3g at step %zu\n", d, i);
        ok = false;
        break;
      }
    }
  }
  if (!ok) {
    std::fprintf(stderr, "error: the naive benchmarks do not compute the real numbers\n");
  } else {
    std::fprintf(stderr, "self check: naive and real agree (largest difference %.2g)\n", worst);
  }
  return ok;
}

namespace {

// ---------------------------------------------------------------------------------
// Controller steps

void run_real(benchmark::State& state, ControllerType type, bool adaptive, const Inputs& in,
              bool expect_updates) {
  const ControllerParams p = params(type);
  ControllerState s = real_state(p);
  if (adaptive) control::estimate(p.estimator, s.est, in.W[in.mask], in.T[in.mask]);  // prime
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    if (adaptive) {
      EstimateResult r = control::estimate(p.estimator, s.est, in.W[k], in.T[k]);
      benchmark::DoNotOptimize(r);
    }
    Command c = control::control_adjust(p, s, in.W[k], in.Wdot[k], in.T[k]);
    benchmark::DoNotOptimize(c);
    benchmark::ClobberMemory();
  }
  const auto want = static_cast<std::int64_t>(adaptive && expect_updates ? i : 0);
  if (s.est.updates != want) fail(state, "the estimate took the other branch");
}

void run_naive(benchmark::State& state, ControllerType type, bool adaptive, const Inputs& in,
               bool expect_updates) {
  const ControllerParams p = params(type);
  NaiveState s = naive_state(p);
  if (adaptive) naive_estimate(p.estimator.broyden, s, in.nW[in.mask], in.nT[in.mask]);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    if (adaptive) {
      EstimateResult r = naive_estimate(p.estimator.broyden, s, in.nW[k], in.nT[k]);
      benchmark::DoNotOptimize(r);
    }
    NaiveCommand c = naive_control_adjust(p, s, in.nW[k], in.nWdot[k], in.nT[k]);
    benchmark::DoNotOptimize(c.f.data());
    benchmark::ClobberMemory();
  }
  const auto want = static_cast<std::int64_t>(adaptive && expect_updates ? i : 0);
  if (s.updates != want) fail(state, "the estimate took the other branch");
}

void BM_control_locked(benchmark::State& state) {
  const Inputs& in = inputs_update();
  const ControllerParams p = params(ControllerType::tip);
  ControllerState s = real_state(p);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    Command c = control::control_locked(p, s, in.W[k], in.Wdot[k]);
    benchmark::DoNotOptimize(c);
    benchmark::ClobberMemory();
  }
}

void BM_control_wrist(benchmark::State& st) { run_real(st, ControllerType::wrist, false, inputs_update(), false); }
void BM_control_wrist_naive(benchmark::State& st) { run_naive(st, ControllerType::wrist, false, inputs_update(), false); }
void BM_control_tip(benchmark::State& st) { run_real(st, ControllerType::tip, false, inputs_update(), false); }
void BM_control_tip_naive(benchmark::State& st) { run_naive(st, ControllerType::tip, false, inputs_update(), false); }
void BM_control_adaptive_update(benchmark::State& st) { run_real(st, ControllerType::adaptive, true, inputs_update(), true); }
void BM_control_adaptive_update_naive(benchmark::State& st) { run_naive(st, ControllerType::adaptive, true, inputs_update(), true); }
void BM_control_adaptive_below_r_eps(benchmark::State& st) { run_real(st, ControllerType::adaptive, true, inputs_small(), false); }
void BM_control_adaptive_below_r_eps_naive(benchmark::State& st) { run_naive(st, ControllerType::adaptive, true, inputs_small(), false); }

// ---------------------------------------------------------------------------------
// Broyden update alone (eq. 12), its result fed back as the next J

void BM_broyden_update(benchmark::State& state) {
  const BroydenInputs& in = broyden_inputs();
  Mat3 J = Mat3::Identity();
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    J = control::broyden_update(J, in.dW[k], in.dT[k], 0.5);
    benchmark::DoNotOptimize(J);
    benchmark::ClobberMemory();
  }
  if (!J.allFinite()) fail(state, "J went non-finite");
}

void BM_broyden_update_naive(benchmark::State& state) {
  const BroydenInputs& in = broyden_inputs();
  MatrixXd J = MatrixXd::Identity(3, 3);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    J = naive_broyden_update(J, in.ndW[k], in.ndT[k], 0.5);
    benchmark::DoNotOptimize(J.data());
    benchmark::ClobberMemory();
  }
  if (!J.allFinite()) fail(state, "J went non-finite");
}

// ---------------------------------------------------------------------------------
// Guarded 3x3 solve, both branches

void solve_real(benchmark::State& state, bool singular) {
  const SolveInputs& in = solve_inputs(singular);
  const SolveKind want = singular ? SolveKind::damped : SolveKind::exact;
  std::size_t i = 0;
  bool right = true;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    SolveResult r = control::guarded_solve(in.m[k], in.b[k]);
    right &= r.kind == want;
    benchmark::DoNotOptimize(r);
  }
  if (!right) fail(state, "the solve took the other branch");
}

void solve_naive(benchmark::State& state, bool singular) {
  const SolveInputs& in = solve_inputs(singular);
  const SolveKind want = singular ? SolveKind::damped : SolveKind::exact;
  std::size_t i = 0;
  bool right = true;
  for (auto _ : state) {
    const std::size_t k = i++ & in.mask;
    NaiveSolve r = naive_guarded_solve(in.nm[k], in.nb[k]);
    right &= r.kind == want;
    benchmark::DoNotOptimize(r.x.data());
    benchmark::ClobberMemory();
  }
  if (!right) fail(state, "the solve took the other branch");
}

void BM_guarded_solve_exact(benchmark::State& st) { solve_real(st, false); }
void BM_guarded_solve_exact_naive(benchmark::State& st) { solve_naive(st, false); }
void BM_guarded_solve_damped(benchmark::State& st) { solve_real(st, true); }
void BM_guarded_solve_damped_naive(benchmark::State& st) { solve_naive(st, true); }

}  // namespace

BENCHMARK(BM_control_locked);
BENCHMARK(BM_control_wrist);
BENCHMARK(BM_control_wrist_naive);
BENCHMARK(BM_control_tip);
BENCHMARK(BM_control_tip_naive);
BENCHMARK(BM_control_adaptive_update);
BENCHMARK(BM_control_adaptive_update_naive);
BENCHMARK(BM_control_adaptive_below_r_eps);
BENCHMARK(BM_control_adaptive_below_r_eps_naive);
BENCHMARK(BM_broyden_update);
BENCHMARK(BM_broyden_update_naive);
BENCHMARK(BM_guarded_solve_exact);
BENCHMARK(BM_guarded_solve_exact_naive);
BENCHMARK(BM_guarded_solve_damped);
BENCHMARK(BM_guarded_solve_damped_naive);

}  // namespace keyhole::bench

namespace keyhole::bench {
namespace {

// Google Benchmark 1.7's CSV reporter takes its counter columns from the first
// benchmark it reports and aborts when a later one adds a counter ("All counters
// must be present in each run"); ours differ per benchmark (rtf, trials_per_s). This
// one writes the same columns with a fixed set of counter names, blank where a
// benchmark has none, and leaves the context preamble on the console.
const std::vector<std::string> kCounterNames = {"restarts", "rtf",     "trials_per_s", "nodes",
                                                 "springs",  "ns_per_spring", "render_ms",
                                                 "png_ms"};

std::string csv_quote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

class CsvReporter : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override {
    std::ostream& out = GetOutputStream();
    out << "name,iterations,real_time,cpu_time,time_unit,bytes_per_second,items_per_second,"
           "label,error_occurred,error_message";
    for (const auto& c : kCounterNames) out << "," << csv_quote(c);
    out << "\n";
    return true;
  }

  void ReportRuns(const std::vector<Run>& runs) override {
    std::ostream& out = GetOutputStream();
    out.precision(6);
    for (const Run& r : runs) {
      out << csv_quote(r.benchmark_name()) << ",";
      if (r.error_occurred) {
        out << ",,,,,,," << "true," << csv_quote(r.error_message);
        for (std::size_t i = 0; i < kCounterNames.size(); ++i) out << ",";
        out << "\n";
        continue;
      }
      if (r.run_type == Run::RT_Aggregate && r.aggregate_unit == benchmark::kPercentage) {
        // the coefficient of variation: a fraction, not a time (1.7 scales it as one)
        out << r.iterations << "," << 100.0 * r.real_accumulated_time << ","
            << 100.0 * r.cpu_accumulated_time << ",%,";
      } else {
        out << r.iterations << "," << r.GetAdjustedRealTime() << "," << r.GetAdjustedCPUTime()
            << "," << benchmark::GetTimeUnitString(r.time_unit) << ",";
      }
      for (const char* builtin : {"bytes_per_second", "items_per_second"}) {
        const auto it = r.counters.find(builtin);
        if (it != r.counters.end()) out << it->second.value;
        out << ",";
      }
      out << csv_quote(r.report_label) << ",,";
      for (const auto& c : kCounterNames) {
        out << ",";
        const auto it = r.counters.find(c);
        if (it != r.counters.end()) out << it->second.value;
      }
      out << "\n";
      for (const auto& [name, value] : r.counters) {
        if (name == "bytes_per_second" || name == "items_per_second") continue;
        if (std::find(kCounterNames.begin(), kCounterNames.end(), name) == kCounterNames.end()) {
          std::fprintf(stderr, "warning: counter %s is not in the CSV columns (bench_control.cpp)\n",
                       name.c_str());
        }
      }
    }
  }
};

bool csv_file_requested(int argc, char** argv) {
  bool out = false, csv = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--benchmark_out=", 0) == 0 && a.size() > 16) out = true;
    if (a == "--benchmark_out_format=csv") csv = true;
  }
  return out && csv;
}

}  // namespace
}  // namespace keyhole::bench

#ifdef KEYHOLE_BENCH_MUJOCO
namespace keyhole::bench {
bool mujoco_agrees();  // bench_mujoco.cpp: MuJoCo's W and T against robot::forward
}  // namespace keyhole::bench
#endif

int main(int argc, char** argv) {
  const bool csv = keyhole::bench::csv_file_requested(argc, argv);  // before Initialize eats argv
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (!keyhole::bench::naive_agrees()) return 1;
#ifdef KEYHOLE_BENCH_MUJOCO
  if (!keyhole::bench::mujoco_agrees()) return 1;
#endif
  if (csv) {
    keyhole::bench::CsvReporter file;
    benchmark::RunSpecifiedBenchmarks(nullptr, &file);
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  if (keyhole::bench::g_failed) {
    std::fprintf(stderr, "error: a benchmark did not run the branch it is named after\n");
    return 1;
  }
  return 0;
}
