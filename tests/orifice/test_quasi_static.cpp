// The quasi-static network (orifice.network.solver: quasi_static) against its laws, at
// the foam's shipped defaults, with the shaft prescribed: the held offset's force
// relaxes as the material's relaxation function, an axial pull breaks away at
// mu_s sum N and slides at mu_k sum N, and the answers hold when the mesh is halved.
// The contact solver's dense kernels against Eigen's.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "orifice/contact.hpp"
#include "orifice/network.hpp"
#include "orifice/orifice.hpp"
#include "scene/scene.hpp"

namespace keyhole {
namespace {

// the network kind's own model and state (orifice/network.hpp)
const orifice::NetworkModel& net(const orifice::OrificeModel& m) { return orifice::network_of(m); }
const orifice::NetworkState& net(const orifice::OrificeState& s) { return orifice::network_of(s); }

constexpr double kDt = 1e-3;

struct Probe {
  orifice::OrificeModel m;
  orifice::OrificeState st;
  orifice::Shaft sh;
};

Probe inserted(double spacing = 0.0, int spokes = 0, const std::vector<double>& weights = {},
               const std::vector<double>& times = {}, bool frictionless = false) {
  OrificeConfig cfg = orifice::default_config(OrificeType::foam);
  orifice::set(cfg, "solver", 1.0);
  if (frictionless) {
    orifice::set(cfg, "friction", 0.0);
    orifice::set(cfg, "static_friction", 0.0);
  }
  if (!weights.empty()) {
    orifice::set_list(cfg, "relaxation_weights", weights);
    orifice::set_list(cfg, "relaxation_times", times);
  }
  if (spacing > 0.0) orifice::set(cfg, "spacing", spacing);
  if (spokes > 0) orifice::set(cfg, "spokes", spokes);
  Probe p{orifice::build_orifice(cfg), {}, {}};
  p.st = orifice::initial_state(p.m);
  p.sh.W = Vec3(cfg.point.x(), 0.0, cfg.point.z());
  p.sh.u = Vec3::UnitY();
  p.sh.length = 0.30;
  p.sh.radius = 0.011;
  orifice::relax(p.m, p.st, p.sh);
  return p;
}

double normal_sum(const Probe& p) {
  double n = 0.0;
  for (int wi = 0; wi < net(p.st).wall.w; ++wi) {
    if (net(p.st).wall.bond[std::size_t(wi)] == orifice::Bond::open) continue;
    Vec3 at, nrm;
    double d = 0.0;
    if (orifice::shaft_nearest(p.sh, net(p.st).wall.x.segment<3>(3 * wi), at, nrm, d))
      n += net(p.st).wall.lam.segment<3>(3 * wi).dot(nrm);
  }
  return n;
}

struct Pull {
  double k0 = 0.0;                               // N/m, the lateral force per offset at once
  double peak = 0.0, slide = 0.0, normal = 0.0;  // N
};

// A 0.1 mm lateral offset held from one step on: the force, over its value at once,
// follows the material's relaxation function E(t) / E0 = g_inf + sum g_i exp(-t / tau_i)
void expect_held_offset_relaxes_as_the_material(Probe p) {
  const orifice::Load l0 = orifice::step(p.m, p.st, p.sh, kDt);
  orifice::Shaft off = p.sh;
  off.W.x() += 1e-4;  // 0.1 mm across
  orifice::Load l = orifice::step(p.m, p.st, off, kDt);
  const double f0 = l.F.x() - l0.F.x();
  ASSERT_LT(f0, 0.0) << "the tissue pushes back";
  std::printf("lateral stiffness at once: %.1f N/m\n", -f0 / 1e-4);
  const orifice::Relaxation& rel = net(p.m).relaxation;
  ASSERT_LT(rel.g_inf, 1.0);
  ASSERT_GE(rel.arms(), 1);
  double t = kDt;
  for (double at : {0.5, 1.0, 2.0, 5.0, 10.0, 30.0}) {
    while (t < at - 1e-9) {
      l = orifice::step(p.m, p.st, off, kDt);
      t += kDt;
    }
    double law = rel.g_inf;
    for (int i = 0; i < rel.arms(); ++i) law += rel.g[std::size_t(i)] * std::exp(-at / rel.tau[std::size_t(i)]);
    const double ratio = (l.F.x() - l0.F.x()) / f0;
    std::printf("t %.1f s: F/F(0+) %.5f, the material's %.5f\n", at, ratio, law);
    EXPECT_NEAR(ratio, law, 1e-3) << "at " << at << " s";
  }
}

// the foam's defaults: one arm (long_term_ratio 0.8, creep_time 2 s)
TEST(QuasiStatic, HeldOffsetRelaxesAsTheMaterial) { expect_held_offset_relaxes_as_the_material(inserted()); }

// a Prony series from the scene's keys: two arms and a constant, the form of the rectal
// wall's relaxation over a minute (a fast and a slow arm)
TEST(QuasiStatic, HeldOffsetRelaxesAsATwoArmPronySeries) {
  Probe p = inserted(0.0, 0, {0.25, 0.25}, {1.0, 10.0});
  ASSERT_EQ(net(p.m).relaxation.arms(), 2);
  EXPECT_DOUBLE_EQ(net(p.m).relaxation.g_inf, 0.5);
  expect_held_offset_relaxes_as_the_material(std::move(p));
}

// A constant lateral load on the probe, from one step on: a force-controlled probe,
// the shaft moved each step by the secant stiffness of the last (the load's own
// stiffness the first time) so that the tissue's push back holds at the load. How far
// it has gone at each time, over how far at kCreepFrom (the loop has converged there:
// sliding nodes make the first steps' stiffness the stuck one's).
struct Creep {
  double x_ref = 0.0;         // m, at kCreepFrom
  std::vector<double> ratio;  // x(t) / x_ref at kCreepTimes
};
constexpr double kCreepFrom = 0.02;  // s
constexpr double kCreepTimes[] = {0.5, 1.0, 2.5, 5.0, 10.0, 20.0};

Creep creep_under(Probe p, double load) {
  const orifice::Load l0 = orifice::step(p.m, p.st, p.sh, kDt);
  orifice::Shaft s = p.sh;
  double x = 0.0, t = 0.0, x_last = 0.0, f_last = 0.0;
  orifice::Load l = l0;
  Creep c;
  double k = 0.0;
  for (double at : kCreepTimes) {
    while (t < at - 1e-9) {
      const double f = l.F.x() - l0.F.x();  // the push back, N (negative)
      if (x != x_last) k = -(f - f_last) / (x - x_last);
      else if (k == 0.0) k = l.stiffness(0, 0);
      x_last = x;
      f_last = f;
      x += (f + load) / k;
      s.W.x() = p.sh.W.x() + x;
      l = orifice::step(p.m, p.st, s, kDt);
      t += kDt;
      if (c.x_ref == 0.0 && t >= kCreepFrom - 1e-9) c.x_ref = x;
    }
    c.ratio.push_back(x / c.x_ref);
  }
  return c;
}

// the creep function of E(t) = E0 (g_inf + (1 - g_inf) exp(-t / tau)): under a constant
// load the strain grows from 1 to 1 / g_inf with the time tau / g_inf
double sls_creep(double g_inf, double tau, double t) {
  return 1.0 / g_inf - (1.0 / g_inf - 1.0) * std::exp(-g_inf * t / tau);
}

// the probe's offset a step late: the law at t - dt, over the law at kCreepFrom - dt
double creep_law(const orifice::Relaxation& rel, double t) {
  return sls_creep(rel.g_inf, rel.tau[0], t - kDt) / sls_creep(rel.g_inf, rel.tau[0], kCreepFrom - kDt);
}

TEST(QuasiStatic, CreepUnderAConstantLoadIsTheMaterialsWithoutFriction) {
  // 0.1 N across the foam at its defaults, friction off: the whole network creeps as
  // its material (one relaxation function for every spring: the correspondence
  // principle holds node by node)
  Probe p = inserted(0.0, 0, {}, {}, true);
  const orifice::Relaxation rel = net(p.m).relaxation;
  ASSERT_EQ(rel.arms(), 1);
  const Creep c = creep_under(std::move(p), 0.1);
  std::printf("x at %.2f s: %.2f um (0.1 N, no friction)\n", kCreepFrom, 1e6 * c.x_ref);
  EXPECT_GT(c.x_ref, 0.0);
  for (std::size_t i = 0; i < std::size(kCreepTimes); ++i) {
    const double law = creep_law(rel, kCreepTimes[i]);
    std::printf("t %.1f s: x/x_ref %.5f, the material's %.5f\n", kCreepTimes[i], c.ratio[i], law);
    EXPECT_NEAR(c.ratio[i] / law, 1.0, 0.01) << "at " << kCreepTimes[i] << " s";
  }
}

TEST(QuasiStatic, CreepUnderAConstantLoadWithFriction) {
  // the same load at the foam's defaults, friction on: the wall nodes stay stuck to the
  // probe (0.1 N is far below breakaway), the contact does not slide, and the creep is
  // the material's again; what friction changes is the offset, stiffer by the stuck
  // nodes' tangential hold
  Probe p = inserted();
  const orifice::Relaxation rel = net(p.m).relaxation;
  const Creep c = creep_under(std::move(p), 0.1);
  const Creep free = creep_under(inserted(0.0, 0, {}, {}, true), 0.1);
  std::printf("x at %.2f s: %.2f um with friction, %.2f um without\n", kCreepFrom, 1e6 * c.x_ref, 1e6 * free.x_ref);
  for (std::size_t i = 0; i < std::size(kCreepTimes); ++i) {
    const double law = creep_law(rel, kCreepTimes[i]);
    std::printf("t %.1f s: x/x_ref %.5f with friction, the material's %.5f\n", kCreepTimes[i], c.ratio[i], law);
    EXPECT_NEAR(c.ratio[i] / law, 1.0, 0.01) << "at " << kCreepTimes[i] << " s";
  }
  EXPECT_LT(c.x_ref, free.x_ref);  // friction holds the probe: less offset for the load
}

// a slow axial pull (1 mm/s for 8 mm, the channel's probe pulled deeper): the largest
// axial force and the one it slides at
void axial(Probe& p, Pull& r) {
  const orifice::Load l0 = orifice::step(p.m, p.st, p.sh, kDt);
  r.normal = normal_sum(p);
  orifice::Shaft s = p.sh;
  for (int k = 1; k <= 8000; ++k) {
    s.W.y() = p.sh.W.y() + 1e-6 * k;
    s.v_W = Vec3(0, 1e-3, 0);
    const double f = -(orifice::step(p.m, p.st, s, kDt).F.y() - l0.F.y());
    r.peak = std::max(r.peak, f);
    r.slide = f;
  }
}

TEST(QuasiStatic, AxialPullBreaksAwayAtStaticAndSlidesAtKineticFriction) {
  Probe p = inserted();
  Pull r;
  axial(p, r);
  const double mu_s = net(p.m).static_friction, mu_k = net(p.m).friction;
  std::printf("sum N %.4f N: peak %.4f (mu_s sum N %.4f), sliding %.4f (mu_k sum N %.4f)\n", r.normal, r.peak,
              mu_s * r.normal, r.slide, mu_k * r.normal);
  ASSERT_GT(mu_s, mu_k);
  EXPECT_NEAR(r.peak / (mu_s * r.normal), 1.0, 0.02);
  EXPECT_NEAR(r.slide / (mu_k * r.normal), 1.0, 0.02);
}

TEST(QuasiStatic, FoamAnswersHoldWhenTheMeshIsHalved) {
  Pull coarse, fine;
  {
    Probe p = inserted();
    const orifice::Load l0 = orifice::step(p.m, p.st, p.sh, kDt);
    orifice::Shaft s = p.sh;
    s.W.x() += 1e-5;
    coarse.k0 = -(orifice::step(p.m, p.st, s, kDt).F.x() - l0.F.x()) / 1e-5;
    Probe q = inserted();
    axial(q, coarse);
  }
  {
    Probe p = inserted(0.0025, 16);
    const orifice::Load l0 = orifice::step(p.m, p.st, p.sh, kDt);
    orifice::Shaft s = p.sh;
    s.W.x() += 1e-5;
    fine.k0 = -(orifice::step(p.m, p.st, s, kDt).F.x() - l0.F.x()) / 1e-5;
    Probe q = inserted(0.0025, 16);
    axial(q, fine);
  }
  std::printf("5 mm, 8 spokes: k %.1f N/m, sliding %.4f N; 2.5 mm, 16 spokes: k %.1f N/m, sliding %.4f N\n", coarse.k0,
              coarse.slide, fine.k0, fine.slide);
  EXPECT_NEAR(fine.k0 / coarse.k0, 1.0, 0.01);
  EXPECT_NEAR(fine.slide / coarse.slide, 1.0, 0.03);
  EXPECT_NEAR(fine.peak / fine.slide, coarse.peak / coarse.slide, 0.01);
}

TEST(ContactKernels, InverseAndSolveAreEigens) {
  const int n = 37, ld = 40;
  Eigen::MatrixXd R = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd A = R * R.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(ld, ld), T = Eigen::MatrixXd::Zero(ld, ld);
  M.topLeftCorner(n, n) = A;
  ASSERT_TRUE(orifice::spd_invert(M.data(), T.data(), n, ld));
  EXPECT_LE((M.topLeftCorner(n, n) * A - Eigen::MatrixXd::Identity(n, n)).norm(), 1e-12);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(ld, ld);
  const Eigen::MatrixXd G = Eigen::MatrixXd::Random(n, n) + 3.0 * Eigen::MatrixXd::Identity(n, n);
  B.topLeftCorner(n, n) = G;
  Eigen::VectorXd b = Eigen::VectorXd::Random(n), x = b;
  ASSERT_TRUE(orifice::lu_solve(B.data(), x.data(), n, ld));
  EXPECT_LE((G * x - b).norm(), 1e-12 * b.norm());
  // not positive definite: refused
  M.topLeftCorner(n, n) = -A;
  EXPECT_FALSE(orifice::spd_invert(M.data(), T.data(), n, ld));
}

}  // namespace
}  // namespace keyhole
