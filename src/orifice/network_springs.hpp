// The network's springs, shared by its two solvers (network.cpp's damped step and
// network_static.cpp's quasi-static one): the compression plateau, the block
// shear's rest projection, and the band assembly of 3x3 blocks.
#pragma once

#include <algorithm>
#include <utility>
#include <vector>

#include "orifice/band.hpp"
#include "orifice/network.hpp"

namespace keyhole::orifice::springs {

// Tension of a spring stretched by dl (negative: compressed), with the compression
// plateau: linear to -plateau_strain * rest, then `plateau_ratio` as stiff.
inline bool on_plateau(const NetworkModel& m, const Spring& sp, double dl) {
  return m.plateau_strain > 0.0 && dl < -m.plateau_strain * sp.rest;
}
inline double spring_force(const NetworkModel& m, const Spring& sp, double dl) {
  if (!on_plateau(m, sp, dl)) return sp.k * dl;
  const double knee = -m.plateau_strain * sp.rest;
  return sp.k * (knee + m.plateau_ratio * (dl - knee));
}
inline double spring_energy(const NetworkModel& m, const Spring& sp, double dl) {
  if (!on_plateau(m, sp, dl)) return 0.5 * sp.k * dl * dl;
  const double knee = -m.plateau_strain * sp.rest;
  const double past = dl - knee;
  return 0.5 * sp.k * knee * knee + sp.k * knee * past + 0.5 * m.plateau_ratio * sp.k * past * past;
}

inline Vec3 rest_normal_part(const NetworkModel& m, std::size_t k, const Vec3& v) {
  const Vec3& u0 = m.spring_u0[k];
  return v - u0.dot(v) * u0;
}
// The springs' and anchors' forces on every node at x with their creep arms relaxed,
// the material scaled by `scale` (its long-term part: the damped solver's
// long_term_ratio, the quasi-static one's g_inf), into f (overwritten).
inline void long_term_forces(const NetworkModel& m, const std::vector<Vec3>& x, double scale, std::vector<Vec3>& f) {
  std::fill(f.begin(), f.end(), Vec3::Zero());
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    const Vec3 d = x[sp.j] - x[sp.i];
    const double len = d.norm();
    if (len <= 0.0) continue;
    Vec3 fs = (scale * spring_force(m, sp, len - sp.rest) / len) * d;
    if (sp.shear > 0.0) fs -= -(scale * sp.shear) * rest_normal_part(m, k, d - m.spring_d0[k]);
    f[sp.i] += fs;
    f[sp.j] -= fs;
  }
  for (const Anchor& an : m.anchors) f[an.i] -= scale * an.k * (x[an.i] - m.rest[an.i]);
}

// adds the 3x3 block B (symmetric) between nodes i and j (K_ii += B, K_jj += B,
// K_ij = K_ji -= B), to the upper triangle
inline void add_pair(std::vector<double>& band, int b, int i, int j, const Mat3& B) {
  if (i < j) std::swap(i, j);
  for (int r = 0; r < 3; ++r) {
    double* Ui = band::row(band, b, 3 * i + r);
    double* Uj = band::row(band, b, 3 * j + r);
    for (int c = 0; c < 3; ++c) {
      if (c >= r) {
        Ui[3 * i + c] += B(r, c);
        Uj[3 * j + c] += B(r, c);
      }
      Uj[3 * i + c] -= B(r, c);
    }
  }
}

inline void add_node(std::vector<double>& band, int b, int i, const Mat3& B) {
  for (int r = 0; r < 3; ++r) {
    double* Ui = band::row(band, b, 3 * i + r);
    for (int c = r; c < 3; ++c) Ui[3 * i + c] += B(r, c);
  }
}

}  // namespace keyhole::orifice::springs
