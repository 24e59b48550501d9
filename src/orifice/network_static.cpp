// The network's quasi-static solver.
//
// The tissue has no mass and no damping. Its springs and anchors relax by one Prony
// series (the model's Relaxation), the same for every spring, so that about a
// preloaded rest the whole network is one linear viscoelastic body. static_relax
// finds that rest: the long-term equilibrium (Newton, the arms relaxed) with the wall
// nodes the shaft holds on their points of the shaft. There the network is
// linearised (its instantaneous tangent, with the plateau's slope and the tensed
// springs' geometric stiffness) and condensed onto its wall nodes: the wall's
// compliance, one band solve per wall coordinate. A step is the contact solve on the
// wall (contact.cpp), then one band solve that carries the wall's state to every
// node. The linearisation holds while a step's displacements stay small against the
// preload's geometry (mm against the channel's cm); every relax renews it.
#include "orifice/network_static.hpp"

#include <algorithm>
#include <cmath>

#include "orifice/band.hpp"
#include "orifice/contact.hpp"
#include "orifice/network_springs.hpp"

namespace keyhole::orifice::detail {

namespace {

using namespace springs;

inline Vec3 at3(const std::vector<double>& v, int i) { return Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]); }

// Spring k's tangent block at separation d (|d| = len > 0): its material stiffness
// times `scale` (g_inf: the long-term equilibrium; 1: the instantaneous tangent),
// the plateau's slope past the knee, and the geometric stiffness of its long-term
// tension (a compressed spring's is left out: K stays positive definite). Returns
// the long-term tension.
double spring_tangent(const NetworkModel& m, std::size_t k, const Vec3& d, double len, double scale, Mat3& B) {
  const Spring& sp = m.springs[k];
  const Vec3 u = d / len;
  const double dl = len - sp.rest;
  const double g_inf = m.relaxation.g_inf;
  const double kt = (on_plateau(m, sp, dl) ? m.plateau_ratio : 1.0) * sp.k * scale;
  const double tension = g_inf * spring_force(m, sp, dl);
  const double g = std::max(0.0, tension / len);
  B.noalias() = (kt - g) * (u * u.transpose());
  B.diagonal().array() += g;
  if (sp.shear > 0.0) B += sp.shear * scale * m.spring_across[k];
  return tension;
}

// Assembles and factors the tangent at st.x with the material scaled by `scale`;
// the nodes marked in st.fixed are held (their rows and columns the identity).
bool factor_tangent(const NetworkModel& m, NetworkState& st, double scale) {
  const int n = static_cast<int>(3 * m.rest.size()), b = m.band;
  std::fill(st.band.begin(), st.band.end(), 0.0);
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    const Vec3 d = st.x[sp.j] - st.x[sp.i];
    const double len = d.norm();
    Mat3& B = st.t_spring[k];
    if (len > 0.0) spring_tangent(m, k, d, len, scale, B);
    else B.setZero();
    const bool fi = st.fixed[sp.i], fj = st.fixed[sp.j];
    if (!fi && !fj) add_pair(st.band, b, sp.i, sp.j, B);
    else if (!fi) add_node(st.band, b, sp.i, B);
    else if (!fj) add_node(st.band, b, sp.j, B);
  }
  for (const Anchor& an : m.anchors)
    if (!st.fixed[an.i]) add_node(st.band, b, an.i, an.k * scale * Mat3::Identity());
  for (std::size_t i = 0; i < m.rest.size(); ++i)
    if (st.fixed[i]) add_node(st.band, b, static_cast<int>(i), Mat3::Identity());
  return band::cholesky(st.band, n, b, st.inv_diag);
}

double long_term_energy(const NetworkModel& m, const std::vector<Vec3>& x) {
  const double g_inf = m.relaxation.g_inf;
  double e = 0.0;
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    const Vec3 d = x[sp.j] - x[sp.i];
    e += g_inf * spring_energy(m, sp, d.norm() - sp.rest);
    if (sp.shear > 0.0) e += 0.5 * g_inf * sp.shear * rest_normal_part(m, k, d - m.spring_d0[k]).squaredNorm();
  }
  for (const Anchor& an : m.anchors) e += 0.5 * g_inf * an.k * (x[an.i] - m.rest[an.i]).squaredNorm();
  return e;
}

// Linearises the network at st.x, which it takes as the new preload: the instantaneous
// tangent's factor, the wall's compliance (a band solve per wall coordinate) and the
// forces lam_p that hold the wall there.
void linearise(const NetworkModel& m, NetworkState& st, const Eigen::VectorXd& lam_p) {
  const int n = static_cast<int>(3 * m.rest.size()), w = static_cast<int>(m.wall.size());
  std::fill(st.fixed.begin(), st.fixed.end(), 0);
  if (!factor_tangent(m, st, 1.0)) {
    // not reachable: the anchors hold every node. Keep the step defined: anchors alone
    std::fill(st.band.begin(), st.band.end(), 0.0);
    for (const Anchor& an : m.anchors) add_node(st.band, m.band, an.i, an.k * Mat3::Identity());
    for (int i = 0; i < n; ++i) band::row(st.band, m.band, i)[i] += 1e-6;
    band::cholesky(st.band, n, m.band, st.inv_diag);
  }
  Eigen::MatrixXd C(3 * w, 3 * w);
  Eigen::VectorXd xp(3 * w);
  for (int a = 0; a < w; ++a) {
    xp.segment<3>(3 * a) = st.x[std::size_t(m.wall[std::size_t(a)])];
    for (int r = 0; r < 3; ++r) {
      std::fill(st.rhs.begin(), st.rhs.end(), 0.0);
      st.rhs[std::size_t(3 * m.wall[std::size_t(a)] + r)] = 1.0;
      band::solve(st.band, st.inv_diag, n, m.band, st.rhs);
      for (int c = 0; c < w; ++c) C.col(3 * a + r).segment<3>(3 * c) = at3(st.rhs, m.wall[std::size_t(c)]);
    }
  }
  C = 0.5 * (C + C.transpose()).eval();  // symmetric to the bit (the solves are to rounding)
  wall_preload(st.wall, C, xp, lam_p);
  st.xp = st.x;
  st.preload_energy = long_term_energy(m, st.x);
  st.linear = true;
  ++st.preloads;
}

void static_relax_impl(const NetworkModel& m, NetworkState& st, const Shaft& sh) {
  const int n = static_cast<int>(3 * m.rest.size()), w = static_cast<int>(m.wall.size());
  Wall& wall = st.wall;
  Eigen::VectorXd lam_p = Eigen::VectorXd::Zero(3 * w);
  for (int round = 0; round < 8; ++round) {
    // the bound nodes on their points, the free ones the shaft has reached bound where
    // they land
    std::fill(st.fixed.begin(), st.fixed.end(), 0);
    for (int a = 0; a < w; ++a) {
      const int i = m.wall[std::size_t(a)];
      Vec3 at, nrm;
      double d = 0.0;
      if (wall.bond[std::size_t(a)] == Bond::open && shaft_nearest(sh, st.x[std::size_t(i)], at, nrm, d) &&
          d < sh.radius) {
        wall.bond[std::size_t(a)] = Bond::stuck;
        wall.stick[std::size_t(a)] = sh.R.transpose() * (at + sh.radius * nrm - sh.W);
      }
      if (wall.bond[std::size_t(a)] == Bond::open) continue;
      st.x[std::size_t(i)] = sh.W + sh.R * wall.stick[std::size_t(a)];
      st.fixed[std::size_t(i)] = 1;
    }
    // Newton on the free nodes
    for (int it = 0; it < 50; ++it) {
      long_term_forces(m, st.x, m.relaxation.g_inf, st.force);
      if (!factor_tangent(m, st, m.relaxation.g_inf)) break;
      for (std::size_t i = 0; i < m.rest.size(); ++i) {
        const Vec3 f = st.fixed[i] ? Vec3::Zero() : st.force[i];
        st.rhs[3 * i] = f.x(), st.rhs[3 * i + 1] = f.y(), st.rhs[3 * i + 2] = f.z();
      }
      band::solve(st.band, st.inv_diag, n, m.band, st.rhs);
      double largest = 0.0;
      for (std::size_t i = 0; i < m.rest.size(); ++i) {
        const Vec3 dx = at3(st.rhs, static_cast<int>(i));
        st.x[i] += dx;
        largest = std::max(largest, dx.norm());
      }
      if (largest < 1e-12) break;  // m
    }
    // what holds the bound nodes; a node the shaft would have to pull goes free
    long_term_forces(m, st.x, m.relaxation.g_inf, st.force);
    bool changed = false;
    for (int a = 0; a < w; ++a) {
      const int i = m.wall[std::size_t(a)];
      lam_p.segment<3>(3 * a).setZero();
      if (wall.bond[std::size_t(a)] == Bond::open) continue;
      const Vec3 f = -st.force[std::size_t(i)];
      Vec3 at, nrm;
      double d = 0.0;
      if (shaft_nearest(sh, st.x[std::size_t(i)], at, nrm, d) && f.dot(nrm) < 0.0) {
        wall.bond[std::size_t(a)] = Bond::open;
        changed = true;
        continue;
      }
      lam_p.segment<3>(3 * a) = f;
    }
    if (!changed) {
      // and none of the free ones inside the shaft
      for (int a = 0; a < w && !changed; ++a) {
        Vec3 at, nrm;
        double d = 0.0;
        changed = wall.bond[std::size_t(a)] == Bond::open &&
                  shaft_nearest(sh, st.x[std::size_t(m.wall[std::size_t(a)])], at, nrm, d) && d < sh.radius;
      }
    }
    if (!changed) break;
  }
  for (int a = 0; a < w; ++a)
    if (wall.bond[std::size_t(a)] == Bond::sliding) wall.bond[std::size_t(a)] = Bond::stuck;
  linearise(m, st, lam_p);
}

Load static_step_impl(const NetworkModel& m, NetworkState& st, const Shaft& sh, double dt) {
  if (!st.linear) {
    // never relaxed: linear about where it stands, unloaded
    linearise(m, st, Eigen::VectorXd::Zero(3 * static_cast<Eigen::Index>(m.wall.size())));
  }
  Load load = wall_step(m.relaxation, WallFriction{m.friction, m.static_friction}, m.wall_area, st.wall, sh, dt);
  // every node from the wall's state: x = xp + K^-1 (y_u on the wall nodes)
  const int n = static_cast<int>(3 * m.rest.size());
  std::fill(st.rhs.begin(), st.rhs.end(), 0.0);
  for (std::size_t a = 0; a < m.wall.size(); ++a) {
    const int i = m.wall[a];
    for (int r = 0; r < 3; ++r) st.rhs[std::size_t(3 * i + r)] = st.wall.y_u(3 * static_cast<Eigen::Index>(a) + r);
  }
  band::solve(st.band, st.inv_diag, n, m.band, st.rhs);
  double fastest = 0.0;
  for (std::size_t i = 0; i < m.rest.size(); ++i) {
    const Vec3 x1 = st.xp[i] + at3(st.rhs, static_cast<int>(i));
    fastest = std::max(fastest, (x1 - st.x[i]).squaredNorm());
    st.x[i] = x1;
  }
  // the wall nodes where the contact solve put them (the band solve agrees to rounding)
  for (std::size_t a = 0; a < m.wall.size(); ++a) st.x[std::size_t(m.wall[a])] = st.wall.x.segment<3>(3 * static_cast<Eigen::Index>(a));
  for (const Spring& sp : m.springs)
    load.peak_strain = std::max(load.peak_strain, std::abs((st.x[sp.j] - st.x[sp.i]).norm() - sp.rest) / sp.rest);
  load.node_rate = std::sqrt(fastest) / dt;
  return load;
}

double static_energy_impl(const NetworkModel& m, const NetworkState& st, const Shaft&) {
  if (!st.linear) return long_term_energy(m, st.x);
  return st.preload_energy + wall_energy(m.relaxation, st.wall);
}

}  // namespace

Load static_step(const NetworkModel& m, NetworkState& st, const Shaft& sh, double dt) {
  return static_step_impl(m, st, sh, dt);
}
void static_relax(const NetworkModel& m, NetworkState& st, const Shaft& sh) { static_relax_impl(m, st, sh); }
double static_energy(const NetworkModel& m, const NetworkState& st) { return static_energy_impl(m, st, Shaft{}); }

}  // namespace keyhole::orifice::detail
