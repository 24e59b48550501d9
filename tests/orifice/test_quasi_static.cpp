// The quasi-static network (orifice.network.solver: quasi_static) against its laws, at
// the foam's shipped defaults, with the shaft prescribed: the held offset's force
// relaxes as the material's relaxation function, an axial pull breaks away at
// mu_s sum N and slides at mu_k sum N, and the answers hold when the mesh is halved.
// The contact solver's dense kernels against Eigen's.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "fem/linear.hpp"
#include "orifice/contact.hpp"
#include "orifice/fem_tissue.hpp"
#include "orifice/network.hpp"
#include "orifice/orifice.hpp"
#include "scene/scene.hpp"
#include "target/target.hpp"

namespace keyhole {
namespace {

// the kinds' own models and states (orifice/network.hpp, orifice/fem_tissue.hpp): the
// quasi-static network and the finite elements share the condensed wall
const orifice::NetworkModel& net(const orifice::OrificeModel& m) { return orifice::network_of(m); }
bool is_fem(const orifice::OrificeModel& m) { return m.type == OrificeType::fem; }
const orifice::Relaxation& relaxation(const orifice::OrificeModel& m) {
  return is_fem(m) ? orifice::fem_of(m).relaxation : net(m).relaxation;
}
double mu_s(const orifice::OrificeModel& m) { return is_fem(m) ? orifice::fem_of(m).mu_s : net(m).static_friction; }
double mu_k(const orifice::OrificeModel& m) { return is_fem(m) ? orifice::fem_of(m).mu_k : net(m).friction; }

constexpr double kDt = 1e-3;

struct Probe {
  orifice::OrificeModel m;
  orifice::OrificeState st;
  orifice::Shaft sh;
};

// the probe along the channel's axis through the tissue `cfg` builds, relaxed there
Probe probe_through(const OrificeConfig& cfg) {
  Probe p{orifice::build_orifice(cfg), {}, {}};
  p.st = orifice::initial_state(p.m);
  p.sh.W = Vec3(cfg.point.x(), 0.0, cfg.point.z());
  p.sh.u = Vec3::UnitY();
  p.sh.length = 0.30;
  p.sh.radius = 0.011;
  orifice::relax(p.m, p.st, p.sh);
  return p;
}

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
  return probe_through(cfg);
}

const orifice::Wall& wall_of(const Probe& p) {
  return is_fem(p.m) ? orifice::fem_of(p.st).wall : orifice::network_of(p.st).wall;
}

double normal_sum(const Probe& p) {
  const orifice::Wall& wall = wall_of(p);
  double n = 0.0;
  for (int wi = 0; wi < wall.w; ++wi) {
    if (wall.bond[std::size_t(wi)] == orifice::Bond::open) continue;
    Vec3 at, nrm;
    double d = 0.0;
    if (orifice::shaft_nearest(p.sh, wall.x.segment<3>(3 * wi), at, nrm, d))
      n += wall.lam.segment<3>(3 * wi).dot(nrm);
  }
  return n;
}

struct Pull {
  double k0 = 0.0;                               // N/m, the lateral force per offset at once
  double peak = 0.0, slide = 0.0, normal = 0.0;  // N
  double normal_end = 0.0;                       // N, sum N when the pull ends
  double slide_total = 0.0;  // N, the sliding force itself (slide is less the force at rest)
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
  const orifice::Relaxation& rel = relaxation(p.m);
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
  ASSERT_EQ(relaxation(p.m).arms(), 2);
  EXPECT_DOUBLE_EQ(relaxation(p.m).g_inf, 0.5);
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

// 0.1 N across the tissue at its defaults, friction off: the whole tissue creeps as its
// material (one relaxation function for all of it: the correspondence principle holds
// node by node), to 1 % of the creep function
void expect_creep_follows_the_material(Probe p) {
  const orifice::Relaxation rel = relaxation(p.m);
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

TEST(QuasiStatic, CreepUnderAConstantLoadIsTheMaterialsWithoutFriction) {
  expect_creep_follows_the_material(inserted(0.0, 0, {}, {}, true));
}

TEST(QuasiStatic, CreepUnderAConstantLoadWithFriction) {
  // the same load at the foam's defaults, friction on: the wall nodes stay stuck to the
  // probe (0.1 N is far below breakaway), the contact does not slide, and the creep is
  // the material's again; what friction changes is the offset, stiffer by the stuck
  // nodes' tangential hold
  Probe p = inserted();
  const orifice::Relaxation rel = relaxation(p.m);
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
    const double F = orifice::step(p.m, p.st, s, kDt).F.y();
    const double f = -(F - l0.F.y());
    r.peak = std::max(r.peak, f);
    r.slide = f;
    r.slide_total = -F;
  }
  r.normal_end = normal_sum(p);
}

TEST(QuasiStatic, AxialPullBreaksAwayAtStaticAndSlidesAtKineticFriction) {
  Probe p = inserted();
  Pull r;
  axial(p, r);
  const double mu_s = ::keyhole::mu_s(p.m), mu_k = ::keyhole::mu_k(p.m);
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

// ---- the finite-element tissue (orifice.type: fem) against the same laws: the foam's
// channel as tetrahedra at element size h. The laws hold at any h (the wall's
// condensation is exact): these run at 5 mm, twice the shipped size, to stay quick.
constexpr double kCoarse = 0.005;  // m

Probe fem_inserted(double h = 0.0, bool frictionless = false, fem::Law law = fem::Law::neo_hookean,
                   double modulus = 0.0) {
  OrificeConfig cfg = orifice::default_config(OrificeType::fem);
  if (h > 0.0) orifice::set(cfg, "element_size", h);
  if (modulus > 0.0) orifice::set(cfg, "modulus", modulus);
  orifice::set(cfg, "law", law == fem::Law::corotational ? 0.0 : 1.0);
  if (frictionless) {
    orifice::set(cfg, "friction", 0.0);
    orifice::set(cfg, "static_friction", 0.0);
  }
  return probe_through(cfg);
}

TEST(FemTissue, ATissuePointMovesAsItsTetrahedron) {
  // a point of the continuum is carried by the tetrahedron that holds it, with its
  // barycentric weights: linear elements move every point of an element affinely, so
  // an affine motion of the nodes moves the point exactly so
  OrificeConfig cfg = orifice::default_config(OrificeType::fem);
  orifice::set(cfg, "element_size", 0.005);
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  const std::vector<Vec3>& x = orifice::fem_of(m).mesh.x;
  const Vec3 p = cfg.point + Vec3(0.02, 0.012, -0.007);  // in the band, off the wall
  std::array<int, 4> nodes{};
  std::array<double, 4> w{};
  ASSERT_TRUE(orifice::locate(m, x, p, nodes, w));
  Vec3 at = Vec3::Zero();
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_GE(w[k], -1e-12);
    at += w[k] * x[std::size_t(nodes[k])];
  }
  EXPECT_NEAR(w[0] + w[1] + w[2] + w[3], 1.0, 1e-12);
  EXPECT_LT((at - p).norm(), 1e-12);
  const target::TissuePoint tp(x, nodes, w);
  Mat3 A;
  A << 1.01, 0.02, -0.01, 0.0, 0.98, 0.03, 0.015, 0.0, 1.02;
  const Vec3 b(1e-3, -2e-3, 5e-4);
  std::vector<Vec3> moved(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) moved[i] = A * x[i] + b;
  EXPECT_LT((tp.displacement(moved) - (A * p + b - p)).norm(), 1e-12);
  // the network has no elements: its points go by their nearest nodes
  const orifice::OrificeModel net = orifice::build_orifice(orifice::default_config(OrificeType::foam));
  EXPECT_FALSE(orifice::locate(net, orifice::rest_nodes(net), p, nodes, w));
}

TEST(FemTissue, HeldOffsetRelaxesAsTheMaterial) {
  Probe p = fem_inserted(kCoarse);
  std::printf("%zu tetrahedra, %zu wall nodes\n", orifice::fem_of(p.m).mesh.tets.size(), orifice::fem_of(p.m).wall.size());
  expect_held_offset_relaxes_as_the_material(std::move(p));
}

// the corotational law: the same relaxation (the law changes the preload, not the
// wall's linear viscoelasticity about it), a stiffness within a few % of the
// neo-Hookean one (both Hooke's at small strain; the squeeze is 5 %)
TEST(FemTissue, CorotationalLawRelaxesAsTheMaterialToo) {
  // the force across under a 0.1 mm offset, less the one before it, per offset
  const auto stiffness = [](Probe p) {
    const orifice::Load l0 = orifice::step(p.m, p.st, p.sh, kDt);
    orifice::Shaft off = p.sh;
    off.W.x() += 1e-4;
    return -(orifice::step(p.m, p.st, off, kDt).F.x() - l0.F.x()) / 1e-4;
  };
  const double k_co = stiffness(fem_inserted(kCoarse, false, fem::Law::corotational));
  const double k_nh = stiffness(fem_inserted(kCoarse, false, fem::Law::neo_hookean));
  std::printf("lateral stiffness: corotational %.1f N/m, neo-Hookean %.1f N/m\n", k_co, k_nh);
  EXPECT_NEAR(k_co / k_nh, 1.0, 0.05);
  expect_held_offset_relaxes_as_the_material(fem_inserted(kCoarse, false, fem::Law::corotational));
}

TEST(FemTissue, CreepUnderAConstantLoadIsTheMaterialsWithoutFriction) {
  expect_creep_follows_the_material(fem_inserted(kCoarse, true));
}

// Coulomb's law at the probe, pulled 8 mm along its axis: once the whole wall slides the
// force is mu_k sum N (sum N as the pull ends: dragging the wall changes it; the force
// itself, not less the one at rest: the squeezed channel's Poisson stretch already
// holds the probe axially). Breakaway is partial slip (as in Cattaneo and Mindlin's
// contact): a wall bound to the probe loads its ends first, they slip while the rest
// still sticks, so the peak lies between mu_k and mu_s sum N, at every stiffness alike
// (with the contact rigid, the continuum has no other stiffness to compare E with:
// 1000 times the modulus gives the same ratios). See docs/orifices.md.
TEST(FemTissue, AxialPullSlidesAtKineticFrictionAfterAPartialSlip) {
  double peak_ratio[2];
  int k = 0;
  for (double E : {30e3, 30e6}) {
    Probe p = fem_inserted(kCoarse, false, fem::Law::neo_hookean, E);
    const double mu_s = ::keyhole::mu_s(p.m), mu_k = ::keyhole::mu_k(p.m);
    Pull r;
    axial(p, r);
    std::printf("E %.0f kPa: sum N %.4f N (%.4f at the end): peak %.4f (mu_s sum N %.4f), sliding %.4f (mu_k sum N "
                "%.4f)\n", 1e-3 * E, r.normal, r.normal_end, r.peak, mu_s * r.normal, r.slide_total, mu_k * r.normal_end);
    EXPECT_GT(r.normal, 0.0);
    EXPECT_NEAR(r.slide_total / (mu_k * r.normal_end), 1.0, 0.02);
    EXPECT_GT(r.peak, mu_k * r.normal);
    EXPECT_LT(r.peak, mu_s * r.normal);
    peak_ratio[k++] = r.peak / r.normal;
  }
  EXPECT_NEAR(peak_ratio[1] / peak_ratio[0], 1.0, 1e-6);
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
