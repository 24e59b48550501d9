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
#include "orifice/probe_answers.hpp"
#include "orifice/orifice.hpp"
#include "scene/scene.hpp"

namespace keyhole {
namespace {

struct Answers : probe_answers::Answers {
  std::size_t tets = 0;
};

Answers answers(double h) {
  OrificeConfig cfg = orifice::default_config(OrificeType::fem);
  orifice::set(cfg, "element_size", h);
  Answers a;
  a.tets = orifice::fem_of(orifice::build_orifice(cfg)).mesh.tets.size();
  std::printf("h %.2f mm (%zu tetrahedra): ", 1e3 * h, a.tets);
  // held 30 s (15 creep times) in 0.1 s steps; pulled 5 mm
  static_cast<probe_answers::Answers&>(a) = probe_answers::answers(cfg, 300, 0.1, 5);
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
