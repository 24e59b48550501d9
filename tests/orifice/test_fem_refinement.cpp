// The finite-element foam under refinement: the element size h at 10, 5 and 2.5 mm (the
// shipped size; 1.25 mm costs minutes a preload, see docs/orifices.md). The probe's
// lateral stiffness at once and at rest (after the creep), and the sliding force of a
// slow axial pull, each change by less from h/2 to h/4 than from h to h/2: they
// converge. (Not yet to the 5 % from h/2 to h/4 a converged default needs: measured
// 5.0-5.1 %, docs/orifices.md.) The Release pass only (label release).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "orifice/fem_tissue.hpp"
#include "orifice/orifice.hpp"
#include "scene/scene.hpp"

namespace keyhole {
namespace {

constexpr double kDt = 1e-3;

struct Answers {
  double k0 = 0.0, k_inf = 0.0;  // N/m, the lateral stiffness at once and relaxed
  double slide = 0.0;            // N, the axial sliding force
  std::size_t tets = 0;
};

Answers answers(double h) {
  OrificeConfig cfg = orifice::default_config(OrificeType::fem);
  orifice::set(cfg, "element_size", h);
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::Shaft sh;
  sh.W = Vec3(cfg.point.x(), 0.0, cfg.point.z());
  sh.u = Vec3::UnitY();
  sh.length = 0.30;
  sh.radius = 0.011;
  Answers a;
  a.tets = orifice::fem_of(m).mesh.tets.size();
  {
    orifice::OrificeState st = orifice::initial_state(m);
    orifice::relax(m, st, sh);
    const orifice::Load l0 = orifice::step(m, st, sh, kDt);
    orifice::Shaft off = sh;
    off.W.x() += 1e-5;
    a.k0 = -(orifice::step(m, st, off, kDt).F.x() - l0.F.x()) / 1e-5;
    // held 30 s (15 creep times): the long-term stiffness, in 0.1 s steps (the law is
    // exact at any step)
    orifice::Load l;
    for (int k = 0; k < 300; ++k) l = orifice::step(m, st, off, 0.1);
    a.k_inf = -(l.F.x() - l0.F.x()) / 1e-5;
  }
  {
    orifice::OrificeState st = orifice::initial_state(m);
    orifice::relax(m, st, sh);
    orifice::Shaft s = sh;
    // 1 mm/s for 5 mm, in 1 ms steps
    for (int k = 1; k <= 5000; ++k) {
      s.W.y() = sh.W.y() + 1e-6 * k;
      s.v_W = Vec3(0, 1e-3, 0);
      a.slide = -orifice::step(m, st, s, kDt).F.y();
    }
  }
  std::printf("h %.2f mm (%zu tetrahedra): lateral stiffness %.1f N/m at once, %.1f N/m relaxed; sliding %.5f N\n",
              1e3 * h, a.tets, a.k0, a.k_inf, a.slide);
  return a;
}

void expect_converging(const char* what, double coarse, double mid, double fine) {
  const double d1 = std::abs(mid / coarse - 1.0), d2 = std::abs(fine / mid - 1.0);
  std::printf("%s: h -> h/2 %+.2f %%, h/2 -> h/4 %+.2f %%\n", what, 100 * (mid / coarse - 1.0), 100 * (fine / mid - 1.0));
  EXPECT_LT(d2, d1) << what;
}

TEST(FemRefinement, TheFoamsAnswersConvergeAsTheElementsShrink) {
  const Answers h = answers(0.01), h2 = answers(0.005), h4 = answers(0.0025);
  expect_converging("lateral stiffness at once", h.k0, h2.k0, h4.k0);
  expect_converging("lateral stiffness relaxed", h.k_inf, h2.k_inf, h4.k_inf);
  expect_converging("sliding force", h.slide, h2.slide, h4.slide);
}

}  // namespace
}  // namespace keyhole
