#include "orifice/orifice.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

namespace keyhole::orifice {

namespace {

// Lateral directions of the channel: e1 across (x for a channel along y), e2 the
// anterior side (+z).
void channel_frame(const Vec3& axis, Vec3& e1, Vec3& e2) {
  Vec3 up = Vec3::UnitZ();
  if (std::abs(axis.dot(up)) > 0.95) up = Vec3::UnitX();
  e2 = (up - up.dot(axis) * axis).normalized();
  e1 = e2.cross(axis);
}

const NetworkSection& section_at(const NetworkConfig& n, double s) {
  double end = 0.0;
  for (const auto& sec : n.sections) {
    end += sec.length;
    if (s <= end + 1e-12) return sec;
  }
  return n.sections.back();
}

// Lumped spring of a block of tissue: k = E A / l.
double block(double modulus, double area, double length) { return modulus * area / length; }

void build_network(const OrificeConfig& cfg, OrificeModel& m) {
  const NetworkConfig& n = cfg.network;
  Vec3 e1, e2;
  channel_frame(m.axis, e1, e2);
  double total = 0.0;
  for (const auto& sec : n.sections) total += sec.length;
  m.channel_length = total;
  const int rings = std::max(2, static_cast<int>(std::lround(total / n.spacing)) + 1);
  const double dy = total / (rings - 1);
  const int sp = n.spokes;
  const double dtheta = 2.0 * std::numbers::pi / sp;
  // node index: ring r, layer l (0 wall, 1 middle), spoke k
  auto idx = [&](int r, int l, int k) { return (r * 2 + l) * sp + ((k % sp) + sp) % sp; };
  m.rest.resize(static_cast<std::size_t>(rings * 2 * sp));
  for (int r = 0; r < rings; ++r) {
    const double s = r * dy;
    const NetworkSection& sec = section_at(n, s);
    const double rw = sec.wall_radius;
    const double rm = 0.5 * (sec.wall_radius + n.outer_radius);
    for (int k = 0; k < sp; ++k) {
      const double th = k * dtheta;
      const Vec3 dir = std::cos(th) * e1 + std::sin(th) * e2;
      const Vec3 c = m.entry + s * m.axis;
      m.rest[idx(r, 0, k)] = c + rw * dir;
      m.rest[idx(r, 1, k)] = c + rm * dir;
    }
  }
  const auto add = [&](int a, int b, double k) {
    m.springs.push_back(Spring{a, b, k, (m.rest[b] - m.rest[a]).norm()});
  };
  for (int r = 0; r < rings; ++r) {
    const double s = r * dy;
    const NetworkSection& sec = section_at(n, s);
    // the ring's share of the channel's length (half at both ends)
    const double h = (r == 0 || r == rings - 1) ? 0.5 * dy : dy;
    const double rw = sec.wall_radius, ro = n.outer_radius;
    const double rm = 0.5 * (rw + ro);
    for (int k = 0; k < sp; ++k) {
      const double th = k * dtheta;
      // tissue between the wall and the middle ring, and around each ring
      add(idx(r, 0, k), idx(r, 1, k), block(sec.modulus, 0.5 * (rw + rm) * dtheta * h, rm - rw));
      add(idx(r, 0, k), idx(r, 0, k + 1), block(sec.wall_modulus, sec.wall_thickness * h, rw * dtheta));
      add(idx(r, 1, k), idx(r, 1, k + 1), block(sec.modulus, (ro - rm) * 0.5 * h, rm * dtheta));
      // and along the channel, to the next ring
      if (r + 1 < rings) {
        const NetworkSection& next = section_at(n, s + dy);
        const double e = 0.5 * (sec.modulus + next.modulus);
        const double ew = 0.5 * (sec.wall_modulus + next.wall_modulus);
        const double tw = 0.5 * (sec.wall_thickness + next.wall_thickness);
        add(idx(r, 0, k), idx(r + 1, 0, k), block(ew, rw * dtheta * tw, dy));
        add(idx(r, 1, k), idx(r + 1, 1, k), block(e, rm * dtheta * (ro - rm), dy));
      }
      // the anchoring tissue, stiffer or softer by side: lateral, anterior, posterior
      const double c2 = std::cos(th) * std::cos(th), s1 = std::sin(th);
      const double side = s1 >= 0 ? sec.anchor_anterior : sec.anchor_posterior;
      const double ea = c2 * sec.anchor_lateral + (1.0 - c2) * side;
      const Vec3 dir = std::cos(th) * e1 + std::sin(th) * e2;
      const Vec3 at = m.entry + s * m.axis + ro * dir;
      const int i = idx(r, 1, k);
      m.anchors.push_back(Anchor{i, at, block(ea, 0.5 * (rm + ro) * dtheta * h, ro - rm)});
      m.wall.push_back(idx(r, 0, k));
    }
  }
  // each node's own stiffness (contact included for wall nodes)
  std::vector<double> kn(m.rest.size(), 0.0);
  for (const auto& s : m.springs) {
    kn[s.i] += s.k;
    kn[s.j] += s.k;
  }
  for (const auto& a : m.anchors) kn[a.i] += a.k;
  for (auto w : m.wall) kn[w] += m.contact_stiffness;
  // node damping c = relaxation_time * k_node; the step needs its inverse
  m.mobility.resize(m.rest.size());
  for (std::size_t i = 0; i < kn.size(); ++i) m.mobility[i] = 1.0 / (m.relaxation_time * kn[i]);
}

// Tension of a spring stretched by dl (negative: compressed), with the compression
// plateau: linear to -plateau_strain * rest, then `plateau_ratio` as stiff.
inline double spring_force(const OrificeModel& m, const Spring& sp, double dl) {
  const double knee = -m.plateau_strain * sp.rest;
  if (m.plateau_strain <= 0.0 || dl >= knee) return sp.k * dl;
  return sp.k * (knee + m.plateau_ratio * (dl - knee));
}

inline double spring_energy(const OrificeModel& m, const Spring& sp, double dl) {
  const double knee = -m.plateau_strain * sp.rest;
  if (m.plateau_strain <= 0.0 || dl >= knee) return 0.5 * sp.k * dl * dl;
  const double past = dl - knee;
  return 0.5 * sp.k * knee * knee + sp.k * knee * past + 0.5 * m.plateau_ratio * sp.k * past * past;
}

}  // namespace

OrificeModel build_orifice(const OrificeConfig& cfg) {
  OrificeModel m;
  m.type = cfg.type;
  m.A = cfg.point;
  m.fulcrum = cfg.fulcrum;
  m.entry = cfg.point;
  m.axis = cfg.axis.normalized();
  if (cfg.type == OrificeType::foam || cfg.type == OrificeType::rectal) {
    const NetworkConfig& n = cfg.network;
    m.contact_stiffness = n.contact_stiffness;
    m.lateral_damping = n.lateral_damping;
    m.friction = n.friction;
    m.axial_damping = n.axial_damping;
    m.relaxation_time = n.relaxation_time;
    m.plateau_strain = n.plateau_strain;
    m.plateau_ratio = n.plateau_ratio;
    build_network(cfg, m);
  }
  return m;
}

OrificeState initial_state(const OrificeModel& m) {
  OrificeState s;
  s.x = m.rest;
  s.force.assign(m.rest.size(), Vec3::Zero());
  return s;
}

namespace {

// Contact of one wall node with the shaft: the node is pushed out to the probe's
// surface (unilateral), the shaft gets the opposite push, lateral damping and
// regularised Coulomb friction along the shaft. Returns false when not touching.
inline bool contact(const OrificeModel& m, const Shaft& sh, const Vec3& x, Vec3& on_node,
                    Vec3& on_shaft, Vec3& at) {
  const double s = sh.u.dot(x - sh.W);
  if (s < 0.0 || s > sh.length) return false;  // beyond the tip: tissue is free
  at = sh.W + s * sh.u;
  const Vec3 r = x - at;
  const double d = r.norm();
  const double pen = sh.radius - d;
  if (pen <= 0.0 || d <= 0.0) return false;
  const Vec3 n = r / d;
  const double fn = m.contact_stiffness * pen;
  on_node = fn * n;
  const Vec3 v = sh.velocity(at);
  const double va = sh.u.dot(v);
  const Vec3 v_lat = v - va * sh.u;
  // 5 mm/s regularises Coulomb's law so the friction stays a smooth force
  constexpr double v0 = 5e-3;
  const double f_ax = -(m.friction * fn * va / std::sqrt(va * va + v0 * v0) + m.axial_damping * va);
  on_shaft = -on_node - m.lateral_damping * v_lat + f_ax * sh.u;
  return true;
}

}  // namespace

Load step(const OrificeModel& m, OrificeState& st, const Shaft& sh, double dt) {
  Load load;
  if (m.type == OrificeType::fulcrum) {
    // closest point of the shaft's line to A
    const double s = sh.u.dot(m.A - sh.W);
    const Vec3 p = sh.W + s * sh.u;
    const Vec3 e = p - m.A;
    const Vec3 e_lat = e - sh.u.dot(e) * sh.u;
    const Vec3 v = sh.velocity(p);
    const double va = sh.u.dot(v);
    const Vec3 F = -m.fulcrum.stiffness * e_lat - m.fulcrum.damping * (v - va * sh.u) -
                   m.fulcrum.axial_damping * va * sh.u;
    load.F = F;
    load.M_W = (p - sh.W).cross(F);
    load.contacts = 1;
    return load;
  }
  if (m.rest.empty()) return load;

  auto& f = st.force;
  std::fill(f.begin(), f.end(), Vec3::Zero());
  for (const Spring& sp : m.springs) {
    const Vec3 d = st.x[sp.j] - st.x[sp.i];
    const double len = d.norm();
    if (len <= 0.0) continue;
    const Vec3 fs = (spring_force(m, sp, len - sp.rest) / len) * d;
    f[sp.i] += fs;
    f[sp.j] -= fs;
  }
  // the tissue between the node and the jaw (pelvis) resists the node's displacement
  // from rest in every direction; `point` (on the jaw) only places it for drawing
  for (const Anchor& a : m.anchors) f[a.i] -= a.k * (st.x[a.i] - m.rest[a.i]);
  for (const auto w : m.wall) {
    Vec3 on_node, on_shaft, at;
    if (!contact(m, sh, st.x[w], on_node, on_shaft, at)) continue;
    f[w] += on_node;
    load.F += on_shaft;
    load.M_W += (at - sh.W).cross(on_shaft);
    ++load.contacts;
  }
  // overdamped nodes: c x' = F
  for (std::size_t i = 0; i < st.x.size(); ++i) st.x[i] += (dt * m.mobility[i]) * f[i];
  return load;
}

double strain(const OrificeState& s, const Spring& sp) {
  return ((s.x[sp.j] - s.x[sp.i]).norm() - sp.rest) / sp.rest;
}

double energy(const OrificeModel& m, const OrificeState& st, const Shaft& sh) {
  double e = 0.0;
  if (m.type == OrificeType::fulcrum) {
    const Vec3 p = sh.W + sh.u.dot(m.A - sh.W) * sh.u;
    const Vec3 d = p - m.A;
    const Vec3 lat = d - sh.u.dot(d) * sh.u;
    return 0.5 * m.fulcrum.stiffness * lat.squaredNorm();
  }
  for (const Spring& sp : m.springs) {
    e += spring_energy(m, sp, (st.x[sp.j] - st.x[sp.i]).norm() - sp.rest);
  }
  for (const Anchor& a : m.anchors) e += 0.5 * a.k * (st.x[a.i] - m.rest[a.i]).squaredNorm();
  for (const auto w : m.wall) {
    const Vec3& x = st.x[w];
    const double s = sh.u.dot(x - sh.W);
    if (s < 0.0 || s > sh.length) continue;
    const double pen = sh.radius - (x - (sh.W + s * sh.u)).norm();
    if (pen > 0.0) e += 0.5 * m.contact_stiffness * pen * pen;
  }
  return e;
}

double stable_dt(const OrificeModel& m) {
  // Gershgorin: the stiffness matrix's largest eigenvalue at node i is at most twice
  // its total stiffness, so explicit Euler on c x' = -K x is stable while
  // dt < 2 c / (2 k) = relaxation_time.
  return m.rest.empty() ? 1e9 : m.relaxation_time;
}

}  // namespace keyhole::orifice
