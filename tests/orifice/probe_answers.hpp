// What the fem tests ask of the continuum, with the probe through the channel at its
// entry: its lateral stiffness at once and after a hold, and the sliding force of a
// slow axial pull (test_fem_refinement.cpp, test_fem_mesh.cpp).
#pragma once

#include <cstdio>

#include "orifice/orifice.hpp"
#include "scene/scene.hpp"

namespace keyhole::probe_answers {

struct Answers {
  double k0 = 0.0, k_inf = 0.0;  // N/m, the lateral stiffness at once and relaxed
  double slide = 0.0;            // N, the axial sliding force
};

// The probe (radius 11 mm) along y through the channel, the tissue relaxed about it:
// k0 under a 0.01 mm lateral offset, k_inf after holding it `hold_steps` steps of
// `hold_dt` (the law is exact at any step), `slide` after pulling it at 1 mm/s for
// `pull_mm` in 1 ms steps.
inline Answers answers(const OrificeConfig& cfg, int hold_steps, double hold_dt, int pull_mm) {
  constexpr double kDt = 1e-3;
  const orifice::OrificeModel m = orifice::build_orifice(cfg);
  orifice::Shaft sh;
  sh.W = Vec3(cfg.point.x(), 0.0, cfg.point.z());
  sh.u = Vec3::UnitY();
  sh.length = 0.30;
  sh.radius = 0.011;
  Answers a;
  {
    orifice::OrificeState st = orifice::initial_state(m);
    orifice::relax(m, st, sh);
    const orifice::Load l0 = orifice::step(m, st, sh, kDt);
    orifice::Shaft off = sh;
    off.W.x() += 1e-5;
    a.k0 = -(orifice::step(m, st, off, kDt).F.x() - l0.F.x()) / 1e-5;
    orifice::Load l;
    for (int k = 0; k < hold_steps; ++k) l = orifice::step(m, st, off, hold_dt);
    a.k_inf = -(l.F.x() - l0.F.x()) / 1e-5;
  }
  {
    orifice::OrificeState st = orifice::initial_state(m);
    orifice::relax(m, st, sh);
    orifice::Shaft s = sh;
    for (int k = 1; k <= 1000 * pull_mm; ++k) {
      s.W.y() = sh.W.y() + 1e-6 * k;
      s.v_W = Vec3(0, 1e-3, 0);
      a.slide = -orifice::step(m, st, s, kDt).F.y();
    }
  }
  std::printf("lateral stiffness %.3f N/m at once, %.3f N/m relaxed; sliding %.6f N\n", a.k0, a.k_inf, a.slide);
  return a;
}

}  // namespace keyhole::probe_answers
