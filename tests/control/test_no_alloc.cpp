// A control step makes no heap allocation. Global operator new/delete are
// replaced by counting versions (malloc/free underneath, so sanitizers still see
// every block); the count is taken only inside a CountAllocations scope, on the
// thread that opened it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include "control/controller.hpp"
#include "control/linalg.hpp"
#include "orifice/orifice.hpp"
#include "sensor/sensor.hpp"
#include "sim/target.hpp"
#include "orifice/network.hpp"
#include "target/target.hpp"

namespace {



thread_local bool t_counting = false;
thread_local long t_allocations = 0;

void* allocate(std::size_t n) {
  if (t_counting) ++t_allocations;
  return std::malloc(n == 0 ? 1 : n);
}

void* allocate_aligned(std::size_t n, std::align_val_t al) {
  if (t_counting) ++t_allocations;
  const auto a = static_cast<std::size_t>(al);
  const std::size_t size = (n + a - 1) / a * a;  // aligned_alloc wants a multiple
  return std::aligned_alloc(a, size == 0 ? a : size);
}

void* or_throw(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

}  // namespace

// GCC pairs the inlined replacement new with free() and warns of a mismatch; both
// sides are ours and consistent (malloc/aligned_alloc with free).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) { return or_throw(allocate(n)); }
void* operator new[](std::size_t n) { return or_throw(allocate(n)); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return allocate(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return allocate(n); }
void* operator new(std::size_t n, std::align_val_t a) { return or_throw(allocate_aligned(n, a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return or_throw(allocate_aligned(n, a)); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate_aligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocate_aligned(n, a);
}

void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

#pragma GCC diagnostic pop

namespace keyhole::control {
namespace {

// Counts the allocations made on this thread while it lives.
class CountAllocations {
 public:
  CountAllocations() {
    t_allocations = 0;
    t_counting = true;
  }
  ~CountAllocations() { t_counting = false; }
  long count() const { return t_allocations; }
};

// Keeps a value observable so the compiler cannot drop the call that made it.
template <class T>
void keep(const T& v) {
  asm volatile("" : : "r"(&v) : "memory");
}

// the scene defaults, which are the paper's scenes: J of eq. 8, kp 60, ki 20, kd 30,
// Broyden alpha 0.5, r_eps 0.1 mm, consecutive; 500 Hz control
Mat3 plant_J() { return orifice::plant_jacobian(default_scene().orifice); }

ControllerParams params(ControllerType type) {
  ControllerConfig c = default_scene().controller;
  c.type = type;
  return make_params(c, 0.002);
}

const Vec3 kW0(0.25, 0.0, -0.30);
const Vec3 kT0(0.25, 0.30, -0.30);
const Vec3 kDeltaT(0.010, 0.0, 0.0);

TEST(NoAlloc, TheCounterSeesAVector) {
  long n = 0;
  {
    CountAllocations c;
    std::vector<double> v(100);
    keep(v);
    keep(v.data());
    n = c.count();
  }
  EXPECT_GE(n, 1);
}

TEST(NoAlloc, ControlLocked) {
  const ControllerParams p = params(ControllerType::tip);
  ControllerState s = init_controller(p, plant_J(), kW0, kT0, kDeltaT, Vec3::Zero());
  const Vec3 W = kW0 + Vec3(1e-3, 0, 0), Wdot(1e-3, 0, 0);
  CountAllocations c;
  const Command cmd = control_locked(p, s, W, Wdot);
  keep(cmd);
  EXPECT_EQ(c.count(), 0);
}

TEST(NoAlloc, TissueNetworkStep) {
  // the rectal network (creep, friction) with the probe moving: contacts made and
  // lost, factor refreshes, slips; the first step sizes nothing either
  const orifice::OrificeModel m = orifice::build_orifice(orifice::default_config(OrificeType::rectal));
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.u = m.axis;
  long n = 0;
  std::int64_t refreshed = 0;
  {
    CountAllocations c;
    for (int k = 0; k < 300; ++k) {
      sh.W = m.entry - 0.2 * m.axis + Vec3(0.004 * std::sin(0.02 * k), 0.003 * std::sin(0.01 * k), 0.0);
      sh.v_W = Vec3(0.08 * std::cos(0.02 * k), 0.03 * std::cos(0.01 * k), 0.0);
      const orifice::Load l = orifice::step(m, st, sh, 1e-3);
      keep(l);
    }
    n = c.count();
    refreshed = orifice::network_of(st).factorizations;
  }
  EXPECT_EQ(n, 0);
  EXPECT_GT(refreshed, 1);  // the factor was really refreshed inside the counted steps
}

// A condensed wall (the quasi-static network's, the finite elements') with the probe
// swinging across and along the channel: contacts bound and let go, sliders, the bound
// set's updates and refactors; with `read_nodes`, the tissue's nodes read every step
// (the field's recovery from the wall). No allocation in the counted steps.
void expect_wall_steps_allocate_nothing(const OrificeConfig& cfg, bool read_nodes) {
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::Shaft sh;
  sh.u = m.axis;
  sh.length = 0.30;
  sh.radius = 0.011;
  sh.W = m.entry - 0.2 * m.axis;
  orifice::relax(m, st, sh);
  long n = 0;
  int contacts = 0;
  double moved = 0.0;
  const Vec3 first = orifice::nodes(m, st)[0];
  {
    CountAllocations c;
    for (int k = 0; k < 300; ++k) {
      sh.W = m.entry - 0.2 * m.axis + Vec3(0.002 * std::sin(0.02 * k), 0.003 * std::sin(0.01 * k), 0.0);
      sh.v_W = Vec3(0.04 * std::cos(0.02 * k), 0.03 * std::cos(0.01 * k), 0.0);
      const orifice::Load l = orifice::step(m, st, sh, 1e-3);
      contacts = std::max(contacts, l.contacts);
      if (read_nodes) moved = std::max(moved, (orifice::nodes(m, st)[0] - first).norm());
      keep(l);
    }
    n = c.count();
  }
  EXPECT_EQ(n, 0);
  EXPECT_GT(contacts, 0);  // the probe really touched the wall inside the counted steps
  if (read_nodes) EXPECT_GT(moved, 0.0);  // the recovered field really moved
}

TEST(NoAlloc, QuasiStaticNetworkStep) {
  OrificeConfig cfg = orifice::default_config(OrificeType::foam);
  orifice::set(cfg, "solver", 1.0);
  expect_wall_steps_allocate_nothing(cfg, false);
}

TEST(NoAlloc, FemStep) {
  OrificeConfig cfg = orifice::default_config(OrificeType::fem);
  orifice::set(cfg, "element_size", 0.005);
  expect_wall_steps_allocate_nothing(cfg, true);
}

class NoAllocAdjust : public ::testing::TestWithParam<ControllerType> {};

TEST_P(NoAllocAdjust, ControlAdjust) {
  const ControllerParams p = params(GetParam());
  ControllerState s = init_controller(p, plant_J(), kW0, kT0, kDeltaT, Vec3::Zero());
  const Vec3 W = kW0 + Vec3(1e-3, 0, 0), Wdot(1e-3, 0, 0);
  const Vec3 T = kT0 + plant_J() * (W - kW0);
  CountAllocations c;
  const Command cmd = control_adjust(p, s, W, Wdot, T);
  keep(cmd);
  EXPECT_EQ(c.count(), 0);
}

TEST_P(NoAllocAdjust, ControlAdjustNearSingularEstimate) {
  // the damped branch of the solve (wrist ignores J_hat, still must not allocate)
  ControllerParams p = params(GetParam());
  ControllerState s = init_controller(p, plant_J(), kW0, kT0, kDeltaT, Vec3::Zero());
  s.est.J_hat.row(2) = s.est.J_hat.row(0) * 1.0 + Eigen::RowVector3d(0, 0, 1e-9);
  const Vec3 W = kW0, Wdot = Vec3::Zero(), T = kT0;
  CountAllocations c;
  const Command cmd = control_adjust(p, s, W, Wdot, T);
  keep(cmd);
  EXPECT_EQ(c.count(), 0);
  if (GetParam() != ControllerType::wrist) {
    EXPECT_EQ(cmd.solve, SolveKind::damped);
  }
}

INSTANTIATE_TEST_SUITE_P(Laws, NoAllocAdjust,
                         ::testing::Values(ControllerType::wrist, ControllerType::tip,
                                           ControllerType::adaptive),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(NoAlloc, EstimateWithUpdate) {
  BroydenParams p;
  EstimatorState s;
  s.J_hat = plant_J();
  ASSERT_EQ(estimate(p, s, kW0, kT0), EstimateResult::primed);
  const Vec3 W = kW0 + Vec3(1e-3, 2e-3, 0), T = kT0 + Vec3(-0.4e-3, 2e-3, 0);
  EstimateResult r;
  long n = 0;
  {
    CountAllocations c;
    r = estimate(p, s, W, T);
    n = c.count();
  }
  EXPECT_EQ(r, EstimateResult::updated);
  EXPECT_EQ(n, 0);
}

TEST(NoAlloc, EstimateBelowREps) {
  BroydenParams p;
  EstimatorState s;
  s.J_hat = plant_J();
  ASSERT_EQ(estimate(p, s, kW0, kT0), EstimateResult::primed);
  const Vec3 W = kW0 + Vec3(1e-6, 0, 0), T = kT0 + Vec3(-0.5e-6, 0, 0);
  EstimateResult r;
  long n = 0;
  {
    CountAllocations c;
    r = estimate(p, s, W, T);
    n = c.count();
  }
  EXPECT_EQ(r, EstimateResult::below_threshold);
  EXPECT_EQ(n, 0);
}

TEST(NoAlloc, EstimatePriming) {
  BroydenParams p;
  EstimatorState s;
  long n = 0;
  {
    CountAllocations c;
    const EstimateResult r = estimate(p, s, kW0, kT0);
    keep(r);
    n = c.count();
  }
  EXPECT_EQ(n, 0);
}

class NoAllocEstimator : public ::testing::TestWithParam<EstimatorType> {};

TEST_P(NoAllocEstimator, UpdatesWithoutTheHeap) {
  const EstimatorType t = GetParam();
  const EstimatorParams p =
      t == EstimatorType::rls || t == EstimatorType::dynamic_broyden ? estimator_params(t, {{"lambda", 0.98}})
      : t == EstimatorType::kalman                                  ? estimator_params(t, {}, {{"Q", 1e-8 * Mat3::Identity()}})
                                                                    : estimator_params(t);
  EstimatorState s = init_estimator(p, plant_J());
  // fixed has nothing to prime: its gate never opens
  ASSERT_EQ(estimate(p, s, kW0, kT0),
            GetParam() == EstimatorType::fixed ? EstimateResult::below_threshold : EstimateResult::primed);
  long n = 0;
  {
    CountAllocations c;
    for (int k = 1; k <= 20; ++k) {
      const Vec3 W = kW0 + 1e-3 * Vec3(std::sin(k), std::cos(2.0 * k), std::sin(3.0 * k));
      const EstimateResult r = estimate(p, s, W, kT0 + 0.9 * (W - kW0), Vec3(1e-5, 0, 0));
      keep(r);
    }
    n = c.count();
  }
  EXPECT_EQ(n, 0);
  EXPECT_EQ(s.updates, GetParam() == EstimatorType::fixed ? 0 : 20);
}

INSTANTIATE_TEST_SUITE_P(Family, NoAllocEstimator,
                         ::testing::Values(EstimatorType::fixed, EstimatorType::broyden,
                                           EstimatorType::rls, EstimatorType::kalman,
                                           EstimatorType::dynamic_broyden),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(NoAlloc, SensorReadAndTargetMotion) {
  // the measure and target stages: a delayed, noisy, dropping sensor and a cubic path
  SensorConfig c = sensor::config(SensorType::sampled);
  sensor::set(c, "rate_hz", 100.0);
  sensor::set(c, "latency_s", 0.05);
  sensor::set(c, "noise_sd", 1e-4);
  sensor::set(c, "dropout", 0.1);
  sensor::Reader sensor(c, 1e-3, {1, 2, 3});
  sensor.start(0, kT0);
  TargetConfig g;
  g.type = TargetType::path;
  target::set(g, "interpolation", 1.0);
  target::set_list(g, "times", {0.0, 0.1, 0.3});
  target::set_points(g, "points", {Vec3::Zero(), Vec3(1e-3, 0, 0), Vec3(1e-3, 1e-3, 0)});
  const target::TargetMotion target(g);
  long n = 0;
  {
    CountAllocations count;
    for (int k = 1; k <= 400; ++k) {
      const double t = 1e-3 * k;
      const Vec3 x = kT0 + target.offset(t);
      keep(target.velocity(t));
      keep(sensor.read(k, x));
    }
    n = count.count();
  }
  EXPECT_EQ(n, 0);
}

TEST(NoAlloc, GuardedSolveBothBranches) {
  const Vec3 b(0.01, -0.005, 0.002);
  const Mat3 J = plant_J();
  Mat3 singular = J;
  singular.row(2) = 2.0 * singular.row(0);
  SolveResult exact{}, damped{};
  long n = 0;
  {
    CountAllocations c;
    exact = guarded_solve(J, b);
    damped = guarded_solve(singular, b);
    n = c.count();
  }
  EXPECT_EQ(exact.kind, SolveKind::exact);
  EXPECT_EQ(damped.kind, SolveKind::damped);
  EXPECT_EQ(n, 0);
}

TEST(NoAlloc, BroydenUpdate) {
  const Vec3 dW(1e-3, 2e-3, 0.0), dT(-0.5e-3, 2e-3, 0.0);
  Mat3 next;
  long n = 0;
  {
    CountAllocations c;
    next = broyden_update(Mat3::Identity(), dW, dT, 0.5);
    keep(next);
    n = c.count();
  }
  EXPECT_TRUE(next.allFinite());
  EXPECT_EQ(n, 0);
}

TEST(NoAlloc, HadamardRatio) {
  const Mat3 J = plant_J();
  long n = 0;
  double r = 0.0;
  {
    CountAllocations c;
    r = hadamard_ratio(J);
    keep(r);
    n = c.count();
  }
  EXPECT_NEAR(r, 1.0, 1e-12);
  EXPECT_EQ(n, 0);
}

}  // namespace
}  // namespace keyhole::control
