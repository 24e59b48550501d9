// The spring network around a channel (foam phantom, rectal tissue).
//
// Nodes are overdamped with stiffness-proportional damping: tau K x' = F(x), K the
// tangent stiffness (springs with the plateau's softening, anchors, the contacts that
// are active and the stuck friction springs). For a linear network every mode then
// relaxes with the same time constant tau. Each step is one linearised implicit
// solve, K dx = beta F with beta = 1 - exp(-dt / tau): exact exponential decay of a
// linear network at any dt. K is a band matrix (rings of nodes along the channel);
// its band Cholesky factor (band.hpp) is reused as the preconditioner of a conjugate-gradient
// solve with the current tangent (to a relative residual of 1e-2); a contact made or
// lost updates the factor by rank one per direction, and a solve that needs more
// than a few iterations refactors it.
//
// Springs and anchors are standard linear solids: a long-term spring r k in parallel
// with a Maxwell arm ((1 - r) k, relaxation time tau_s), integrated by backward Euler.
// Friction: each wall node in contact is held by a tangential spring to a stick
// point on the shaft's surface; it slips when its force passes mu_s N and slides at
// mu_k N until it sticks again.
#include <algorithm>
#include <any>
#include <cstdlib>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/Geometry>

#include "orifice/band.hpp"
#include "orifice/kinds.hpp"
#include "orifice/network.hpp"
#include "orifice/network_detail.hpp"
#include "orifice/network_springs.hpp"
#include "orifice/network_static.hpp"
#include "core/text.hpp"

namespace keyhole::orifice {

namespace {

using namespace springs;

// Lateral directions of the channel: e1 across (x for a channel along y), e2 the
// anterior side (+z).
void channel_frame(const Vec3& axis, Vec3& e1, Vec3& e2) {
  Vec3 up = Vec3::UnitZ();
  if (std::abs(axis.dot(up)) > 0.95) up = Vec3::UnitX();
  e2 = (up - up.dot(axis) * axis).normalized();
  e1 = e2.cross(axis);
}

// The network's keys (orifice.network), as its build reads them.
struct Section {
  double length, wall_radius, modulus, wall_modulus, wall_thickness;
  double anchor_lateral, anchor_anterior, anchor_posterior;
};
struct Config {
  double spacing, outer_radius;
  int spokes;
  std::vector<Section> sections;
};

const Section& section_at(const Config& n, double s) {
  double end = 0.0;
  for (const auto& sec : n.sections) {
    end += sec.length;
    if (s <= end + 1e-12) return sec;
  }
  return n.sections.back();
}

// rings of nodes along a channel of this length: one every `spacing`, at least two
int ring_count(double total, double spacing) {
  return std::max(2, static_cast<int>(std::lround(total / spacing)) + 1);
}

// Lumped spring of a block of tissue: k = E A / l.
double block(double modulus, double area, double length) { return modulus * area / length; }

// Shear of a block spring on node j: the relative displacement normal to the block's
// rest direction (small strain: linear and conservative), long-term part and
// Maxwell arm.
inline Vec3 shear_force(const NetworkModel& m, const NetworkState& st, std::size_t k, const Vec3& d, double a) {
  const Spring& sp = m.springs[k];
  const Vec3 et = rest_normal_part(m, k, d - m.spring_d0[k]);
  return -(m.long_term_ratio * sp.shear) * et - a * st.q_shear[k];
}

// len = sqrt(len), inv = 1 / len, in place over n springs: a contiguous loop the
// compiler vectorises (IEEE square roots and quotients are exact in every lane, so
// each clone gives the same bits; this file is built without errno for sqrt). inv
// is inf for a zero length: only springs of positive length read it.
KEYHOLE_SIMD_CLONES void lengths_and_reciprocals(double* __restrict len, double* __restrict inv, int n) {
  for (int k = 0; k < n; ++k) {
    len[k] = std::sqrt(len[k]);
    inv[k] = 1.0 / len[k];
  }
}

// Contact of a wall node with the shaft: false when not touching; else the outward
// normal n, the penetration and the point `at` of the axis.
// The shaft ends in a hemisphere about T: tissue that the tip slides past is pushed
// aside gradually, not swallowed by a flat end.
inline bool touch(const Shaft& sh, const Vec3& x, Vec3& n, double& pen, Vec3& at, double& s) {
  s = sh.u.dot(x - sh.W);
  if (s < 0.0) return false;
  at = sh.W + std::min(s, sh.length) * sh.u;
  const Vec3 r = x - at;
  const double d = r.norm();
  pen = sh.radius - d;
  if (pen <= 0.0 || d <= 0.0) return false;
  n = r / d;
  return true;
}

inline Vec3 stick_point(const NetworkState& st, std::size_t wi, const Shaft& sh) {
  return sh.W + sh.R * st.stick[wi];
}

bool has_friction(const NetworkModel& m) { return m.friction_stiffness > 0.0 && m.static_friction > 0.0; }

// Maxwell-arm factor of the backward-Euler SLS step: q' = a (q + (1 - r) k d(dl))
double arm_factor(const NetworkModel& m, double dt) {
  return m.long_term_ratio < 1.0 ? 1.0 / (1.0 + dt / m.creep_time) : 0.0;
}

// The tangent block of spring k at the current positions (false: degenerate). `a` is
// the Maxwell-arm factor (0: long-term stiffness alone, the quasi-static solve).
// (d = x_j - x_i, len = |d| > 0: the caller has them)
// Returns the spring's tension, long-term part and Maxwell arm.
inline double spring_tangent(const NetworkModel& m, const NetworkState& st, std::size_t k, double a, const Vec3& d,
                             double len, Mat3& B, bool& plat) {
  const Spring& sp = m.springs[k];
  const Vec3 u = d / len;
  const double dl = len - sp.rest;
  const double r = m.long_term_ratio, scale = r + (1.0 - r) * a;
  plat = on_plateau(m, sp, dl);
  const double kt = (plat ? m.plateau_ratio : 1.0) * sp.k * scale;
  // geometric stiffness of a tensed spring (a compressed one's is left out: K stays
  // positive definite; it only changes the approach to rest, not where rest is)
  const double tension = r * spring_force(m, sp, dl) + a * st.q_spring[k];
  const double g = std::max(0.0, tension / len);
  B.noalias() = (kt - g) * (u * u.transpose());
  B.diagonal().array() += g;
  if (sp.shear > 0.0) B += sp.shear * scale * m.spring_across[k];
  return tension;
}

inline bool spring_block(const NetworkModel& m, const NetworkState& st, std::size_t k, double a, Mat3& B,
                         bool& plat) {
  const Spring& sp = m.springs[k];
  const Vec3 d = st.x[sp.j] - st.x[sp.i];
  const double len = d.norm();
  if (len <= 0.0) return false;
  spring_tangent(m, st, k, a, d, len, B, plat);
  return true;
}

inline bool contact_block(const NetworkModel& m, const NetworkState& st, const Shaft& sh, std::size_t wi,
                          bool with_friction, Mat3& B, Vec3& nrm) {
  if (!st.touching[wi]) return false;
  Vec3 at = Vec3::Zero();
  double pen = 0.0, s = 0.0;
  if (!touch(sh, st.x[m.wall[wi]], nrm, pen, at, s)) return false;
  B = m.contact_stiffness * (nrm * nrm.transpose());
  // the stick spring, stuck or sliding: slip is a return mapping of its stick point
  // after the step, so a sliding node can never overtake the shaft within a step
  if (with_friction) B += m.friction_stiffness * (Mat3::Identity() - nrm * nrm.transpose());
  return true;
}

// The tangent K at the current state, block by block (springs, wall contacts), once
// per step: the solve's products and a refreshed factor both read these blocks.
void tangent(const NetworkModel& m, NetworkState& st, const Shaft& sh, double a, bool with_friction) {
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    bool plat = false;
    if (!spring_block(m, st, k, a, st.t_spring[k], plat)) st.t_spring[k].setZero();
    st.t_plateau[k] = plat;
  }
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    Vec3 nrm = Vec3::Zero();
    if (!contact_block(m, st, sh, wi, with_friction, st.t_contact[wi], nrm)) st.t_contact[wi].setZero();
    st.t_normal[wi] = nrm;
  }
  st.t_anchor = m.long_term_ratio + (1.0 - m.long_term_ratio) * a;
}

// Assembles and factors the current tangent (tangent() has run).
void factor(const NetworkModel& m, NetworkState& st) {
  const int n = static_cast<int>(3 * m.rest.size()), b = m.band;
  std::fill(st.band.begin(), st.band.end(), 0.0);
  for (std::size_t k = 0; k < m.springs.size(); ++k)
    add_pair(st.band, b, m.springs[k].i, m.springs[k].j, st.t_spring[k]);
  for (const Anchor& an : m.anchors) add_node(st.band, b, an.i, an.k * st.t_anchor * Mat3::Identity());
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    if (st.touching[wi]) add_node(st.band, b, m.wall[wi], st.t_contact[wi]);
    st.m_touch[wi] = st.touching[wi];
    st.m_normal[wi] = st.t_normal[wi];
  }
  if (!band::cholesky(st.band, n, b, st.inv_diag)) {
    // not reachable with positive stiffnesses; keep the step defined: anchors alone
    std::fill(st.band.begin(), st.band.end(), 0.0);
    for (const Anchor& an : m.anchors) add_node(st.band, b, an.i, an.k * Mat3::Identity());
    for (int i = 0; i < n; ++i) band::row(st.band, b, i)[i] += 1e-6;
    band::cholesky(st.band, n, b, st.inv_diag);
  }
  st.factored = true;
  ++st.factorizations;
}

// Adds (sign +1) or removes (-1) wall node wi's contact block, about `normal`, from
// the factor: rank one along the normal, two across it with friction.
bool contact_rank(const NetworkModel& m, NetworkState& st, std::size_t wi, const Vec3& normal, double sign,
                  bool with_friction) {
  const int n = static_cast<int>(3 * m.rest.size()), p = 3 * m.wall[wi];
  Vec3 dirs[3];
  double k[3];
  int count = 1;
  dirs[0] = normal;
  k[0] = m.contact_stiffness;
  if (with_friction) {
    Vec3 t1 = normal.unitOrthogonal();
    dirs[1] = t1;
    dirs[2] = normal.cross(t1);
    k[1] = k[2] = m.friction_stiffness;
    count = 3;
  }
  double* v[3];
  for (int r = 0; r < count; ++r) {
    v[r] = st.rank_v.data() + static_cast<std::ptrdiff_t>(r) * n;
    const Vec3 d = std::sqrt(k[r]) * dirs[r];
    v[r][p] = d.x();
    v[r][p + 1] = d.y();
    v[r][p + 2] = d.z();
  }
  return band::rank_updates(st.band, st.inv_diag, n, m.band, v, count, p, sign);
}

// Brings the factor's contact set to this step's: a contact made or lost is a
// rank-3 change of K (a full refactor costs a band's width times more).
void sync_contacts(const NetworkModel& m, NetworkState& st, bool with_friction) {
  // the updates' cost, 3 (n - p) b each (its strided column walk measured about 4x
  // slower per term than the factor's), against a refactor's n b^2 / 2
  const double n = 3.0 * static_cast<double>(m.rest.size());
  double cost = 0.0;
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    if (st.m_touch[wi] != st.touching[wi])
      cost += 12.0 * (n - 3.0 * m.wall[wi]) * m.band;
  }
  if (cost == 0.0) return;
  if (cost > 0.5 * n * m.band * m.band) {
    factor(m, st);
    return;
  }
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    if (st.m_touch[wi] == st.touching[wi]) continue;
    bool ok = true;
    if (st.m_touch[wi]) ok = contact_rank(m, st, wi, st.m_normal[wi], -1.0, with_friction);
    if (ok && st.touching[wi]) ok = contact_rank(m, st, wi, st.t_normal[wi], 1.0, with_friction);
    if (!ok) {
      factor(m, st);
      return;
    }
    st.m_touch[wi] = st.touching[wi];
    st.m_normal[wi] = st.t_normal[wi];
    ++st.updates;
  }
}

inline Vec3 at3(const std::vector<double>& v, int i) { return Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]); }
inline void add3(std::vector<double>& v, int i, const Vec3& x) {
  v[3 * i] += x.x();
  v[3 * i + 1] += x.y();
  v[3 * i + 2] += x.z();
}

// out = K p with the tangent blocks of this step
KEYHOLE_SIMD_CLONES void tangent_times(const NetworkModel& m, const NetworkState& st, const std::vector<double>& p,
                   std::vector<double>& out) {
  std::fill(out.begin(), out.end(), 0.0);
  const double* P = p.data();
  double* O = out.data();
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    const double* pi = P + 3 * sp.i;
    const double* pj = P + 3 * sp.j;
    const double dx = pi[0] - pj[0], dy = pi[1] - pj[1], dz = pi[2] - pj[2];
    const Mat3& B = st.t_spring[k];  // symmetric: its lower triangle, read by columns
    const double yx = B(0, 0) * dx + B(1, 0) * dy + B(2, 0) * dz;
    const double yy = B(1, 0) * dx + B(1, 1) * dy + B(2, 1) * dz;
    const double yz = B(2, 0) * dx + B(2, 1) * dy + B(2, 2) * dz;
    double* oi = O + 3 * sp.i;
    double* oj = O + 3 * sp.j;
    oi[0] += yx, oi[1] += yy, oi[2] += yz;
    oj[0] -= yx, oj[1] -= yy, oj[2] -= yz;
  }
  for (const Anchor& an : m.anchors) add3(out, an.i, an.k * st.t_anchor * at3(p, an.i));
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    if (st.touching[wi]) add3(out, m.wall[wi], st.t_contact[wi] * at3(p, m.wall[wi]));
  }
}

inline double dot(const std::vector<double>& a, const std::vector<double>& b) {
  return band::dot(a.data(), b.data(), static_cast<int>(a.size()));
}

// Solves K y = rhs (in st.rhs on entry, y on return) with this step's tangent, K y
// of the last solution y in st.cg_q on entry:
// conjugate gradients preconditioned by the factor of an earlier tangent (kept in
// step with the contact set by rank updates), started from the last step's solution
// at its best scale: a freely relaxing network needs nothing more, so about half
// the foam's steps take no iteration. A solve that does not converge in a few
// iterations refreshes the factor and goes on from where it stands.
//
// The tolerance only shapes the approach to rest, never the rest itself: the forces
// are evaluated exactly every step, so the network stops exactly where they
// balance. A relative residual of 1e-2 changes each step's decay, and so the
// relaxation time, by about 1 % (the relaxation test allows 10 %); 1e-3 took twice
// the conjugate-gradient iterations for a relaxation time within 0.1 %.
constexpr double kSolveTolerance = 1e-2;  // relative residual |F - K y| / |F|
constexpr int kMaxIterations = 6;

KEYHOLE_SIMD_CLONES void solve(const NetworkModel& m, NetworkState& st) {
  auto& res = st.cg_r;
  auto& z = st.cg_z;
  auto& p = st.cg_p;
  auto& Ap = st.cg_q;
  auto& y = st.cg_y;
  const int n = static_cast<int>(res.size()), b = m.band;
  const double fnorm = std::sqrt(dot(st.rhs, st.rhs));
  if (fnorm == 0.0) {
    std::fill(y.begin(), y.end(), 0.0);
    std::fill(st.rhs.begin(), st.rhs.end(), 0.0);
    return;
  }
  const double goal = kSolveTolerance * fnorm;
  // the start: the last solution, scaled to its best multiple in K's energy norm
  // (exp(-dt / tau) while the network relaxes freely; less after a slip's jump).
  // K y is in Ap already: network_step forms it with the blocks.
  const double yKy = dot(y, Ap);
  const double c = yKy > 0.0 ? std::clamp(dot(y, st.rhs) / yKy, 0.0, 1.0) : 0.0;
  for (int i = 0; i < n; ++i) {
    y[i] *= c;
    res[i] = st.rhs[i] - c * Ap[i];
  }
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (attempt > 0) {
      tangent_times(m, st, y, Ap);
      for (int i = 0; i < n; ++i) res[i] = st.rhs[i] - Ap[i];
    }
    if (std::sqrt(dot(res, res)) <= goal) break;
    std::copy(res.begin(), res.end(), z.begin());
    band::solve(st.band, st.inv_diag, n, b, z);
    std::copy(z.begin(), z.end(), p.begin());
    double rz = dot(res, z);
    bool done = false;
    for (int it = 0; it < kMaxIterations && !done; ++it) {
      tangent_times(m, st, p, Ap);
      const double pAp = dot(p, Ap);
      if (!(pAp > 0.0)) break;
      const double alpha = rz / pAp;
      double rr = 0.0;
      for (int i = 0; i < n; ++i) {
        y[i] += alpha * p[i];
        res[i] -= alpha * Ap[i];
        rr += res[i] * res[i];
      }
      ++st.iterations;
      if (std::sqrt(rr) <= goal) {
        done = true;
        break;
      }
      std::copy(res.begin(), res.end(), z.begin());
      band::solve(st.band, st.inv_diag, n, b, z);
      const double rz1 = dot(res, z);
      const double beta = rz1 / rz;
      rz = rz1;
      for (int i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
    if (done) break;
    factor(m, st);  // the factor is stale: refresh it, go on from y
  }
  std::copy(y.begin(), y.end(), st.rhs.begin());
}

}  // namespace

namespace detail {
namespace {

// orifice.network.sections[]: the defaults of a section a scene adds past the type's
constexpr ParamSpec kSectionKeys[] = {
    {"length", ParamType::number, "m", 0, 1, true, {0.02}, "length along the channel"},
    {"wall_radius", ParamType::number, "m", 0, 0.5, true, {0.009},
     "the channel wall's radius at rest (below `instrument.radius`: the tissue squeezes the probe)",
     "< `outer_radius`"},
    {"modulus", ParamType::number, "Pa", 0, 1e9, true, {30e3}, "Young's modulus of the tissue between the nodes"},
    {"wall_modulus", ParamType::number, "Pa", 0, 1e9, true, {30e3}, "modulus of the channel wall's own layer"},
    {"wall_thickness", ParamType::number, "m", 0, 0.05, true, {0.005}, "thickness of that layer"},
    {"anchor_modulus", ParamType::vec3, "Pa", 0, 1e9, true, {30e3, 30e3, 30e3},
     "modulus of the tissue anchoring the channel: lateral (x), anterior (+z), posterior (−z)"},
};

constexpr const char* kSolvers[] = {"damped", "quasi_static"};

// orifice.network, in the order the resolved scene writes them
constexpr ParamSpec kKeys[] = {
    {.key = "solver", .type = ParamType::choice, .unit = "–", .lo = 0, .hi = 1, .lo_open = false, .def = {0},
     .doc = "`damped`: overdamped nodes (C = `relaxation_time` K) with penalty contact and friction springs; "
            "`quasi_static`: no damping, linear viscoelastic about the preloaded rest, contact and friction as "
            "constraints (see [orifices](orifices.md))",
     .choices = kSolvers, .choice_count = 2},
    {"spacing", ParamType::number, "m", 5e-4, 0.1, false, {0.005}, "distance between rings of nodes along the channel"},
    {"spokes", ParamType::integer, "–", 3, 64, false, {8}, "nodes per ring"},
    {"outer_radius", ParamType::number, "m", 0, 1, true, {0.04}, "where the tissue is held (jaw, pelvis)",
     "> every `wall_radius`"},
    {"relaxation_time", ParamType::number, "s", 0, 10, true, {0.01},
     "τ of the damping C = τ K: every mode of a linear network relaxes with it"},
    {"contact_stiffness", ParamType::number, "N/m", 0, 1e6, true, {2000}, "the probe on one wall node (unilateral)"},
    {"lateral_damping", ParamType::number, "N s/m", 0, 1e4, false, {0.5}, "per wall node in contact, across the shaft"},
    {"friction", ParamType::number, "–", 0, 5, false, {0.1}, "μ_k, kinetic Coulomb friction"},
    {"static_friction", ParamType::number, "–", 0, 5, false, {0.15},
     "μ_s, breakaway; with only `friction` written, the larger of this default and `friction`", nullptr, nullptr, 0,
     "friction"},
    {"friction_stiffness", ParamType::number, "N/m", 0, 1e6, false, {2000}, "the stick spring of each wall node in contact",
     "`time.dt` < 2 √(`instrument.mass` / (wall nodes × this))"},
    {"long_term_ratio", ParamType::number, "–", 0, 1, true, {1.0},
     "E∞ / E0 of every spring's standard linear solid (1: no creep)"},
    {"creep_time", ParamType::number, "s", 0, 1e4, true, {1.0}, "relaxation time of the Maxwell arm"},
    {.key = "relaxation_weights", .type = ParamType::number_list, .unit = "–", .lo = 0, .hi = 1, .lo_open = true,
     .def = {},
     .doc = "`quasi_static`: the Prony series' arms, each g_i = E_i / E0 (E(t) = E0 (g∞ + Σ g_i exp(−t / τ_i)), "
            "g∞ = 1 − Σ g_i); written, it replaces `long_term_ratio` and `creep_time`",
     .note = "sum < 1; one per time", .max_items = 8},
    {.key = "relaxation_times", .type = ParamType::number_list, .unit = "s", .lo = 0, .hi = 1e4, .lo_open = true,
     .def = {}, .doc = "`quasi_static`: the arms' relaxation times τ_i", .note = "one per weight", .max_items = 8,
     .increasing = true},
    {"axial_damping", ParamType::number, "N s/m", 0, 1e4, false, {0.5}, "per wall node in contact, along the shaft"},
    {"plateau_strain", ParamType::number, "–", 0, 0.9, false, {0.0},
     "compressive strain where the springs soften (0: linear)"},
    {"plateau_ratio", ParamType::number, "–", 0, 1, true, {1.0},
     "stiffness beyond the plateau strain, as a fraction of the linear one"},
    {"sections", ParamType::records, "–", 0, 0, false, {},
     "stretches of the channel from the entry inwards; a key left out of a section keeps the default section at that "
     "index (past the last one: the last one's)",
     "at least one", kSectionKeys, std::size(kSectionKeys)},
};

Section section_of(const ParamValues& r) {
  const ParamValues v = values_for(r, kSectionKeys);
  const auto num = [&](const char* k) { return param_number(v, kSectionKeys, k); };
  const Vec3 a = param_vec3(v, kSectionKeys, "anchor_modulus");
  return Section{num("length"), num("wall_radius"), num("modulus"), num("wall_modulus"), num("wall_thickness"),
                 a.x(), a.y(), a.z()};
}

Config config_of(const OrificeConfig& cfg) {
  const ParamValues v = values_of(cfg);
  Config n;
  n.spacing = param_number(v, kKeys, "spacing");
  n.spokes = static_cast<int>(param_number(v, kKeys, "spokes"));
  n.outer_radius = param_number(v, kKeys, "outer_radius");
  for (const ParamValues& r : cfg.records) n.sections.push_back(section_of(r));
  if (n.sections.empty()) n.sections.push_back(section_of(ParamValues{}));
  return n;
}

void build_network(const OrificeConfig& cfg, NetworkModel& m) {
  const Config n = config_of(cfg);
  const ParamValues v = values_of(cfg);
  const auto num = [&](const char* k) { return param_number(v, kKeys, k); };
  m.contact_stiffness = num("contact_stiffness");
  m.lateral_damping = num("lateral_damping");
  m.friction = num("friction");
  m.static_friction = num("static_friction");
  m.friction_stiffness = num("friction_stiffness");
  m.axial_damping = num("axial_damping");
  m.relaxation_time = num("relaxation_time");
  m.long_term_ratio = num("long_term_ratio");
  m.creep_time = num("creep_time");
  m.plateau_strain = num("plateau_strain");
  m.plateau_ratio = num("plateau_ratio");
  m.quasi_static = num("solver") == 1;
  // a Prony series of the scene's replaces the one arm (the quasi-static solver's only)
  m.relaxation = prony_series(m.long_term_ratio, m.creep_time, list(cfg, "relaxation_weights"),
                              list(cfg, "relaxation_times"));
  m.long_term_ratio = m.relaxation.g_inf;
  m.outer_radius = n.outer_radius;
  for (const Section& sec : n.sections) m.section_extent.emplace_back(sec.length, sec.wall_radius);
  Vec3 e1, e2;
  channel_frame(m.axis, e1, e2);
  double total = 0.0;
  for (const auto& sec : n.sections) total += sec.length;
  m.channel_length = total;
  const int rings = ring_count(total, n.spacing);
  const double dy = total / (rings - 1);
  const int sp = n.spokes;
  const double dtheta = 2.0 * std::numbers::pi / sp;
  // node index: ring r, layer l (0 wall, 1 middle), spoke k
  auto idx = [&](int r, int l, int k) { return (r * 2 + l) * sp + ((k % sp) + sp) % sp; };
  m.rest.resize(static_cast<std::size_t>(rings * 2 * sp));
  for (int r = 0; r < rings; ++r) {
    const double s = r * dy;
    const Section& sec = section_at(n, s);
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
  const auto add = [&](int a, int b, double k, double shear = 0.0) {
    m.springs.push_back(Spring{a, b, k, (m.rest[b] - m.rest[a]).norm(), shear});
  };
  for (int r = 0; r < rings; ++r) {
    const double s = r * dy;
    const Section& sec = section_at(n, s);
    // the ring's share of the channel's length (half at both ends)
    const double h = (r == 0 || r == rings - 1) ? 0.5 * dy : dy;
    const double rw = sec.wall_radius, ro = n.outer_radius;
    const double rm = 0.5 * (rw + ro);
    for (int k = 0; k < sp; ++k) {
      const double th = k * dtheta;
      // tissue between the wall and the middle ring, and around each ring
      // (the block between wall and middle shears too, G = E / 3 for an incompressible
      // tissue: it holds the wall when friction drags it along or around the shaft)
      const double kr = block(sec.modulus, 0.5 * (rw + rm) * dtheta * h, rm - rw);
      add(idx(r, 0, k), idx(r, 1, k), kr, kr / 3.0);
      add(idx(r, 0, k), idx(r, 0, k + 1), block(sec.wall_modulus, sec.wall_thickness * h, rw * dtheta));
      add(idx(r, 1, k), idx(r, 1, k + 1), block(sec.modulus, (ro - rm) * 0.5 * h, rm * dtheta));
      // and along the channel, to the next ring
      if (r + 1 < rings) {
        const Section& next = section_at(n, s + dy);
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
      m.wall_area.push_back(rw * dtheta * h);  // the node's patch of the channel wall
    }
  }
  finish_network(m);
}

KEYHOLE_SIMD_CLONES Load network_step(const NetworkModel& m, NetworkState& st, const Shaft& sh,
                                      double dt) {
  Load load;
  const double r = m.long_term_ratio;
  const double a = arm_factor(m, dt);
  const bool fric = has_friction(m);
  bool refactor = !st.factored;
  const double scale = r + (1.0 - r) * a;  // the springs' stiffness now, over E0
  auto& f = st.force;
  std::fill(f.begin(), f.end(), Vec3::Zero());
  // K y for the solve's start (y the last step's solution), formed with each block as
  // it is made (tangent_times' arithmetic, in its order): one pass over the springs
  // fewer
  const double* Y = st.cg_y.data();
  double* KY = st.cg_q.data();
  std::fill(st.cg_q.begin(), st.cg_q.end(), 0.0);
  // the lengths first, in passes of their own: the squares (gathered by node), then
  // their roots and reciprocals over contiguous arrays, in SIMD lanes
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    st.t_len[k] = (st.x[sp.j] - st.x[sp.i]).squaredNorm();
  }
  lengths_and_reciprocals(st.t_len.data(), st.t_inv.data(), static_cast<int>(m.springs.size()));
  // then each spring's tension and the axial part of its tangent, in a short loop of
  // their own: in the long loop below this chain (length, plateau, tension, stiffness)
  // held each spring up, too few springs fitting in flight to hide it
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    const double dl = st.t_len[k] - sp.rest;
    const bool plat = on_plateau(m, sp, dl);
    // spring_force, with the plateau test above
    const double knee = -m.plateau_strain * sp.rest;
    const double elastic = plat ? sp.k * (knee + m.plateau_ratio * (dl - knee)) : sp.k * dl;
    const double tension = r * elastic + a * st.q_spring[k];
    const double g = std::max(0.0, tension * st.t_inv[k]);
    st.t_tension[k] = tension;
    st.t_axial[k] = (plat ? m.plateau_ratio : 1.0) * sp.k * scale - g;
    st.t_plateau[k] = plat;
  }
  // each spring's force and, from the same d and |d|, its tangent block and its
  // direction for the creep arms below (the positions do not change until the end)
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    const Vec3 d = st.x[sp.j] - st.x[sp.i];
    const double len = st.t_len[k];
    if (len <= 0.0) {
      st.t_spring[k].setZero();
      st.t_plateau[k] = 0;
      continue;
    }
    // spring_tangent's block, written out (it is symmetric, and this loop is the
    // step's hottest); tests/orifice/test_tangent.cpp holds the two to rounding
    const double inv = st.t_inv[k];
    const Vec3 u = d * inv;
    st.t_dir[k] = u;
    const double dl = len - sp.rest;
    const double tension = st.t_tension[k];
    const double g = std::max(0.0, tension * inv);
    const double c = st.t_axial[k];
    Mat3& B = st.t_spring[k];
    const double ux = u.x(), uy = u.y(), uz = u.z();
    double bxx = c * ux * ux + g, byy = c * uy * uy + g, bzz = c * uz * uz + g;
    double bxy = c * ux * uy, bxz = c * ux * uz, byz = c * uy * uz;
    Vec3 fs = tension * u;
    if (sp.shear > 0.0) {
      // sh_k (I - u0 u0^T), the projector's entries formed as finish_network forms them
      const double sh_k = sp.shear * scale;
      const Vec3& u0 = m.spring_u0[k];
      bxx += sh_k * (1.0 - u0.x() * u0.x()), byy += sh_k * (1.0 - u0.y() * u0.y());
      bzz += sh_k * (1.0 - u0.z() * u0.z());
      bxy -= sh_k * (u0.x() * u0.y()), bxz -= sh_k * (u0.x() * u0.z()), byz -= sh_k * (u0.y() * u0.z());
      fs -= shear_force(m, st, k, d, a);
    }
    B(0, 0) = bxx, B(1, 1) = byy, B(2, 2) = bzz;
    B(0, 1) = B(1, 0) = bxy, B(0, 2) = B(2, 0) = bxz, B(1, 2) = B(2, 1) = byz;
    {
      const double* yi = Y + 3 * sp.i;
      const double* yj = Y + 3 * sp.j;
      const double ex = yi[0] - yj[0], ey = yi[1] - yj[1], ez = yi[2] - yj[2];
      const double kx = bxx * ex + bxy * ey + bxz * ez;
      const double ky = bxy * ex + byy * ey + byz * ez;
      const double kz = bxz * ex + byz * ey + bzz * ez;
      double* oi = KY + 3 * sp.i;
      double* oj = KY + 3 * sp.j;
      oi[0] += kx, oi[1] += ky, oi[2] += kz;
      oj[0] -= kx, oj[1] -= ky, oj[2] -= kz;
    }
    load.peak_strain = std::max(load.peak_strain, std::abs(dl) / sp.rest);
    f[sp.i] += fs;
    f[sp.j] -= fs;
  }
  // the tissue between the node and the jaw (pelvis) resists the node's displacement
  // from rest in every direction; `point` (on the jaw) only places it for drawing
  for (std::size_t k = 0; k < m.anchors.size(); ++k) {
    const Anchor& an = m.anchors[k];
    f[an.i] -= r * an.k * (st.x[an.i] - m.rest[an.i]) + a * st.q_anchor[k];
  }
  st.t_anchor = r + (1.0 - r) * a;
  for (const Anchor& an : m.anchors) add3(st.cg_q, an.i, an.k * st.t_anchor * at3(st.cg_y, an.i));
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    const int w = m.wall[wi];
    Vec3 nrm = Vec3::Zero(), at = Vec3::Zero();
    double pen = 0.0, s = 0.0;
    if (!touch(sh, st.x[w], nrm, pen, at, s)) {
      st.touching[wi] = 0;
      st.stuck[wi] = 0;
      st.t_contact[wi].setZero();
      st.t_normal[wi].setZero();
      continue;
    }
    // the contact's tangent block (with the stick spring, stuck or sliding: slip is
    // a return mapping of its stick point after the step, so a sliding node can
    // never overtake the shaft within a step)
    // kc n n^T (+ kf (I - n n^T)), entry by entry: contact_block's matrix expression
    // to rounding (tests/orifice/test_tangent.cpp)
    {
      const double xx = nrm.x() * nrm.x(), yy = nrm.y() * nrm.y(), zz = nrm.z() * nrm.z();
      const double xy = nrm.x() * nrm.y(), xz = nrm.x() * nrm.z(), yz = nrm.y() * nrm.z();
      const double kc = m.contact_stiffness;
      double cxx = kc * xx, cyy = kc * yy, czz = kc * zz, cxy = kc * xy, cxz = kc * xz, cyz = kc * yz;
      if (fric) {
        const double kf = m.friction_stiffness;
        cxx += kf * (1.0 - xx), cyy += kf * (1.0 - yy), czz += kf * (1.0 - zz);
        cxy -= kf * xy, cxz -= kf * xz, cyz -= kf * yz;
      }
      Mat3& C = st.t_contact[wi];
      C(0, 0) = cxx, C(1, 1) = cyy, C(2, 2) = czz;
      C(0, 1) = C(1, 0) = cxy, C(0, 2) = C(2, 0) = cxz, C(1, 2) = C(2, 1) = cyz;
    }
    st.t_normal[wi] = nrm;
    const double fn = m.contact_stiffness * pen;
    f[w] += fn * nrm;
    Vec3 on_shaft = -fn * nrm;
    load.peak_pressure = std::max(load.peak_pressure, fn / m.wall_area[wi]);
    // the film between probe and tissue: viscous, lateral and along the shaft
    const Vec3 v = sh.velocity(at);
    const double va = sh.u.dot(v);
    on_shaft -= m.lateral_damping * (v - va * sh.u) + m.axial_damping * va * sh.u;
    load.M_W += (at - sh.W).cross(on_shaft);
    if (fric) {
      const Vec3 foot = at + sh.radius * nrm;  // the contact point on the shaft's surface
      if (!st.touching[wi]) {
        // first touch: stuck where it landed
        st.stick[wi] = sh.R.transpose() * (foot - sh.W);
        st.stuck[wi] = 1;
      }
      const Vec3 P = stick_point(st, wi, sh);
      Vec3 delta = (foot - P) - nrm.dot(foot - P) * nrm;  // tangential stretch
      const double stretch = delta.norm();
      const double limit = (st.stuck[wi] ? m.static_friction : m.friction) * fn;
      if (m.friction_stiffness * stretch > limit) {
        // slip: the stick point is dragged until the spring holds mu_k N
        st.stuck[wi] = 0;
        const Vec3 kept = (m.friction * fn / m.friction_stiffness / stretch) * delta;
        st.stick[wi] = sh.R.transpose() * (foot - kept - sh.W);
        delta = kept;
      } else if (!st.stuck[wi]) {
        st.stuck[wi] = 1;  // slowed below mu_k N: sticks again
      }
      const Vec3 ft = -m.friction_stiffness * delta;  // on the node
      f[w] += ft;
      load.F -= ft;
      load.M_W += (foot - sh.W).cross(-ft);  // at the contact point: a moment about W
    }
    st.touching[wi] = 1;
    add3(st.cg_q, w, st.t_contact[wi] * at3(st.cg_y, w));
    load.F += on_shaft;
    ++load.contacts;
  }
  if (refactor) factor(m, st);
  else sync_contacts(m, st, fric);
  for (std::size_t i = 0; i < m.rest.size(); ++i) {
    st.rhs[3 * i] = f[i].x();
    st.rhs[3 * i + 1] = f[i].y();
    st.rhs[3 * i + 2] = f[i].z();
  }
  const double beta = -std::expm1(-dt / m.relaxation_time);
  solve(m, st);
  // creep arms: backward Euler on the change of length the step makes
  const bool creep = r < 1.0;
  if (creep) {
    for (std::size_t k = 0; k < m.springs.size(); ++k) {
      const Spring& sp = m.springs[k];
      if (st.t_len[k] <= 0.0) continue;
      const Vec3 dxj(st.rhs[3 * sp.j], st.rhs[3 * sp.j + 1], st.rhs[3 * sp.j + 2]);
      const Vec3 dxi(st.rhs[3 * sp.i], st.rhs[3 * sp.i + 1], st.rhs[3 * sp.i + 2]);
      const double ddl = beta * st.t_dir[k].dot(dxj - dxi);
      const double kp = (st.t_plateau[k] ? m.plateau_ratio : 1.0) * sp.k;
      st.q_spring[k] = a * (st.q_spring[k] + (1.0 - r) * kp * ddl);
      if (sp.shear > 0.0)
        st.q_shear[k] = a * (st.q_shear[k] + (1.0 - r) * sp.shear * rest_normal_part(m, k, beta * (dxj - dxi)));
    }
    for (std::size_t k = 0; k < m.anchors.size(); ++k) {
      const Anchor& an = m.anchors[k];
      const Vec3 dx(st.rhs[3 * an.i], st.rhs[3 * an.i + 1], st.rhs[3 * an.i + 2]);
      st.q_anchor[k] = a * (st.q_anchor[k] + (1.0 - r) * an.k * beta * dx);
    }
  }
  double fastest = 0.0;
  for (std::size_t i = 0; i < m.rest.size(); ++i) {
    const Vec3 dx = beta * Vec3(st.rhs[3 * i], st.rhs[3 * i + 1], st.rhs[3 * i + 2]);
    st.x[i] += dx;
    fastest = std::max(fastest, dx.squaredNorm());
  }
  load.node_rate = std::sqrt(fastest) / dt;
  return load;
}

void network_relax(const NetworkModel& m, NetworkState& st, const Shaft& sh) {
  // Newton on the long-term equilibrium: creep arms relaxed (q = 0); the friction
  // springs keep their stick points (a new contact sticks where it lands), so what
  // friction holds stays held
  std::fill(st.q_spring.begin(), st.q_spring.end(), 0.0);
  std::fill(st.q_shear.begin(), st.q_shear.end(), Vec3::Zero());
  std::fill(st.q_anchor.begin(), st.q_anchor.end(), Vec3::Zero());
  const int n = static_cast<int>(3 * m.rest.size());
  const double r = m.long_term_ratio;
  const bool fric = has_friction(m);
  for (int it = 0; it < 50; ++it) {
    auto& f = st.force;
    long_term_forces(m, st.x, r, f);
    for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
      Vec3 nrm = Vec3::Zero(), at = Vec3::Zero();
      double pen = 0.0, s = 0.0;
      const bool was = st.touching[wi];
      st.touching[wi] = touch(sh, st.x[m.wall[wi]], nrm, pen, at, s);
      if (!st.touching[wi]) {
        st.stuck[wi] = 0;
        continue;
      }
      const int w = m.wall[wi];
      f[w] += m.contact_stiffness * pen * nrm;
      if (!fric) continue;
      const Vec3 foot = at + sh.radius * nrm;
      if (!was) {
        st.stick[wi] = sh.R.transpose() * (foot - sh.W);
        st.stuck[wi] = 1;
      }
      const Vec3 P = stick_point(st, wi, sh);
      f[w] -= m.friction_stiffness * ((foot - P) - nrm.dot(foot - P) * nrm);
    }
    tangent(m, st, sh, 0.0, fric);
    factor(m, st);
    for (std::size_t i = 0; i < m.rest.size(); ++i) {
      st.rhs[3 * i] = f[i].x();
      st.rhs[3 * i + 1] = f[i].y();
      st.rhs[3 * i + 2] = f[i].z();
    }
    band::solve(st.band, st.inv_diag, n, m.band, st.rhs);
    double largest = 0.0;
    for (std::size_t i = 0; i < m.rest.size(); ++i) {
      const Vec3 dx(st.rhs[3 * i], st.rhs[3 * i + 1], st.rhs[3 * i + 2]);
      st.x[i] += dx;
      largest = std::max(largest, dx.norm());
    }
    if (largest < 1e-10) break;  // m: far below anything the tip or the plots resolve
  }
  st.factored = false;  // the step's tangent has the creep arms
  std::fill(st.cg_y.begin(), st.cg_y.end(), 0.0);  // nothing left to relax
}

double network_energy(const NetworkModel& m, const NetworkState& st, const Shaft& sh) {
  double e = 0.0;
  const double r = m.long_term_ratio;
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    e += r * spring_energy(m, sp, (st.x[sp.j] - st.x[sp.i]).norm() - sp.rest);
    if (r < 1.0) e += st.q_spring[k] * st.q_spring[k] / (2.0 * (1.0 - r) * sp.k);
    if (sp.shear > 0.0) {
      const Vec3 d = st.x[sp.j] - st.x[sp.i];
      e += 0.5 * r * sp.shear * rest_normal_part(m, k, d - m.spring_d0[k]).squaredNorm();
      if (r < 1.0) e += st.q_shear[k].squaredNorm() / (2.0 * (1.0 - r) * sp.shear);
    }
  }
  for (std::size_t k = 0; k < m.anchors.size(); ++k) {
    const Anchor& an = m.anchors[k];
    e += 0.5 * r * an.k * (st.x[an.i] - m.rest[an.i]).squaredNorm();
    if (r < 1.0) e += st.q_anchor[k].squaredNorm() / (2.0 * (1.0 - r) * an.k);
  }
  for (std::size_t wi = 0; wi < m.wall.size(); ++wi) {
    Vec3 nrm = Vec3::Zero(), at = Vec3::Zero();
    double pen = 0.0, s = 0.0;
    if (!touch(sh, st.x[m.wall[wi]], nrm, pen, at, s)) continue;
    e += 0.5 * m.contact_stiffness * pen * pen;
    if (has_friction(m) && st.touching[wi]) {
      const Vec3 foot = at + sh.radius * nrm;
      const Vec3 P = stick_point(st, wi, sh);
      const Vec3 delta = (foot - P) - nrm.dot(foot - P) * nrm;
      // an elastic-plastic spring: stretch beyond its slip limit is slip, not energy
      const double cap = (st.stuck[wi] ? m.static_friction : m.friction) * m.contact_stiffness * pen /
                         m.friction_stiffness;
      const double held = std::min(delta.norm(), cap);
      e += 0.5 * m.friction_stiffness * held * held;
    }
  }
  return e;
}

// steel blocks of the jaw, this thick (m), beyond where the network is held
constexpr double kJawBlock = 0.05;

// A section's values from its numbers, in kSectionKeys' order.
ParamValues section_values(double length, double wall_radius, double modulus, double wall_modulus,
                           double wall_thickness, const Vec3& anchor) {
  ParamValues v = param_defaults(kSectionKeys);
  set_param(v, kSectionKeys, "length", length);
  set_param(v, kSectionKeys, "wall_radius", wall_radius);
  set_param(v, kSectionKeys, "modulus", modulus);
  set_param(v, kSectionKeys, "wall_modulus", wall_modulus);
  set_param(v, kSectionKeys, "wall_thickness", wall_thickness);
  set_param(v, kSectionKeys, "anchor_modulus", anchor);
  return v;
}

// The foam and rectal types' documented defaults; the default robot holds the shaft
// along +y from W0 = (0.25, 0, -0.30) to T0 = (0.25, 0.30, -0.30), and each channel
// sits on it.
void network_preset(OrificeType type, OrificeConfig& c) {
  const auto set = [&](const char* k, double x) { set_param(c.values, kKeys, k, x); };
  if (type == OrificeType::rectal) {
    // the anal verge 0.13 m from the tip, the channel along the probe. Sphincter:
    // 30 mm of relaxed muscle (E ~ 30 kPa: shear modulus ~10 kPa by supersonic shear imaging, Gennisson et al., Ultrasound Med
    // Biol 36:789, 2010, times 3) squeezing the probe 3 mm. Rectum: a wider channel
    // (12 mm) held by perirectal fat (3.25 kPa, Samani et al., Phys Med Biol 52:1565,
    // 2007) laterally and posteriorly, and by the prostate anteriorly (24.8 kPa in vivo,
    // Proc IMechE H 237:571, 2023; 17 +- 9 kPa ex vivo, Urology 76:1007, 2010; the
    // 55-63 kPa of Krouskop et al., 1998, are 2-4 times these). The rectal wall itself is a
    // 3 mm layer of 5.18 MPa (human rectal and sigmoid tissue in tension, Christensen
    // et al., SpringerPlus 4, 2015, doi:10.1186/s40064-015-0922-x): a tube that moves
    // as a whole in the soft fat.
    c.point = Vec3(0.25, 0.17, -0.30);
    // the kind's defaults but for a coarser, wider channel
    set("spacing", 0.01);
    set("outer_radius", 0.05);
    // quasi-linear viscoelastic wall (see docs/orifices.md): relaxes to half its
    // instantaneous stiffness in ~5 s; a lubricated probe on mucosa slides at 0.09
    // (a colonoscope's, Tribology Letters 51:377, 2013), breaks away at 1.5 times that
    set("long_term_ratio", 0.5);
    set("creep_time", 5.0);
    set("friction", 0.09);
    set("static_friction", 0.135);
    c.records = {section_values(0.03, 0.008, 30e3, 30e3, 0.005, Vec3(30e3, 30e3, 30e3)),
                 section_values(0.10, 0.012, 10e3, 5.18e6, 0.003, Vec3(3.25e3, 24.8e3, 3.25e3))};
    return;
  }
  // foam, paper §V: a clamping jaw covered with ~2 cm of foam; its near face 0.10 m
  // from the tip. Flexible polyurethane foam: E of order 10-100 kPa (Gibson & Ashby,
  // Cellular Solids, 2nd ed., 1997); 30 kPa here. The jaw lightly squeezes the foam,
  // 0.5 mm onto the 11 mm probe (wall at 10.5 mm). The kind's defaults: rings every
  // 5 mm, 8 spokes, held at 40 mm, 10 ms relaxation, 2000 N/m contacts, a
  // gel-lubricated probe (friction 0.1).
  c.point = Vec3(0.25, 0.20, -0.30);
  // flexible PU foam is linear to ~5 % compression, then follows a plateau of roughly
  // a tenth of its initial stiffness (Gibson & Ashby, ch. 5)
  set("plateau_strain", 0.05);
  set("plateau_ratio", 0.1);
  // creep and stiction: see docs/orifices.md (values not checked against a
  // measurement of this foam)
  set("long_term_ratio", 0.8);
  set("creep_time", 2.0);
  // the wall layer: half the foam between the channel and the middle ring
  c.records = {section_values(0.02, 0.0105, 30e3, 30e3, 0.00775, Vec3(30e3, 30e3, 30e3))};
}

// Every section inside the outer radius; and the friction springs, which pull the
// instrument explicitly (the arm's step): with every wall node stuck the shaft is a
// mass on n_wall k_t, stable while dt sqrt(n_wall k_t / m) < 2 (docs/orifices.md).
void network_check(const Scene& s, std::vector<KeyProblem>& out) {
  const Config n = config_of(s.orifice);
  prony_check("orifice.network", list(s.orifice, "relaxation_weights"), list(s.orifice, "relaxation_times"), out);
  for (std::size_t i = 0; i < n.sections.size(); ++i)
    if (!(n.sections[i].wall_radius < n.outer_radius))
    {
      const std::string at = "orifice.network.sections." + std::to_string(i);
      out.push_back({{at + ".wall_radius", at, "orifice.network.outer_radius"},
                     "must be < orifice.network.outer_radius = " + shortest(n.outer_radius), at + ".wall_radius"});
    }
  const ParamValues v = values_of(s.orifice);
  // (the quasi-static solver has no friction springs: its contacts are constraints)
  if (param_number(v, kKeys, "static_friction") <= 0.0 || param_number(v, kKeys, "solver") == 1) return;
  double total = 0.0;
  for (const auto& sec : n.sections) total += sec.length;
  const double k = ring_count(total, n.spacing) * n.spokes * param_number(v, kKeys, "friction_stiffness");
  const double limit = 2.0 * std::sqrt(s.instrument.mass / k);
  if (s.dt < limit) return;
  out.push_back({{"orifice.network.friction_stiffness", "time.dt"},
                 "the friction springs are unstable at this step: time.dt = " + shortest(s.dt) +
                     " must be < 2 sqrt(instrument.mass / (wall nodes x friction_stiffness)) = " + shortest(limit) +
                     " s",
                 {}});
}

// the springs coloured by strain, the anchors by their stretch from rest
void network_drawing(const NetworkModel& m, const std::vector<Vec3>& x, Drawing& d) {
  // the body the channel runs through: the foam jaw centred on its band, the
  // pelvis's ring at the entry (the anal verge)
  const Vec3 y = Vec3::UnitY();
  d.body.mesh = network_kind().body_mesh(m.type);
  d.body.pose = Iso3::Identity();
  d.body.pose.linear() = Eigen::Quaterniond::FromTwoVectors(y, m.axis).toRotationMatrix();
  d.body.pose.translation() = m.type == OrificeType::rectal ? m.entry : Vec3(m.entry + 0.5 * m.channel_length * m.axis);
  d.body.holding_radius = m.outer_radius;
  if (m.type != OrificeType::rectal) foam_jaw(m.section_extent, m.outer_radius, d.body.boxes);
  if (m.springs.empty() || x.size() != m.rest.size()) return;
  d.segments.reserve(m.springs.size() + m.anchors.size());
  for (const Spring& sp : m.springs) {
    const Vec3& a = x[std::size_t(sp.i)];
    const Vec3& b = x[std::size_t(sp.j)];
    d.segments.push_back(DrawSegment{a, b, ((b - a).norm() - sp.rest) / sp.rest, true});
  }
  for (const Anchor& an : m.anchors) {
    const Vec3& p = x[std::size_t(an.i)];
    const double rest = (an.point - m.rest[std::size_t(an.i)]).norm();
    const double strain = rest > 0 ? ((an.point - p).norm() - rest) / rest : 0.0;
    d.segments.push_back(DrawSegment{p, an.point, strain, true});
  }
}

// the network's trial state at its model's rest
NetworkState network_state(const NetworkModel& m) {
  NetworkState s;
  const std::size_t nodes = m.rest.size(), walls = m.wall.size();
  s.x = m.rest;
  s.q_spring.assign(m.springs.size(), 0.0);
  s.q_shear.assign(m.springs.size(), Vec3::Zero());
  s.q_anchor.assign(m.anchors.size(), Vec3::Zero());
  s.touching.assign(walls, 0);
  s.stuck.assign(walls, 0);
  s.stick.assign(walls, Vec3::Zero());
  s.t_spring.assign(m.springs.size(), Mat3::Zero());
  s.t_contact.assign(walls, Mat3::Zero());
  s.t_plateau.assign(m.springs.size(), 0);
  s.t_normal.assign(walls, Vec3::Zero());
  s.t_dir.assign(m.springs.size(), Vec3::Zero());
  s.t_len.assign(m.springs.size(), 0.0);
  s.t_inv.assign(m.springs.size(), 0.0);
  s.t_tension.assign(m.springs.size(), 0.0);
  s.t_axial.assign(m.springs.size(), 0.0);
  s.m_touch.assign(walls, 0);
  s.m_normal.assign(walls, Vec3::Zero());
  s.force.assign(nodes, Vec3::Zero());
  s.band.assign(3 * nodes * static_cast<std::size_t>(m.band + 1), 0.0);
  s.rhs.assign(3 * nodes, 0.0);
  for (auto* v : {&s.cg_r, &s.cg_z, &s.cg_p, &s.cg_q, &s.cg_y, &s.inv_diag}) v->assign(3 * nodes, 0.0);
  s.rank_v.assign(9 * nodes, 0.0);  // three vectors
  if (m.quasi_static) {
    s.xp = m.rest;
    s.fixed.assign(nodes, 0);
    wall_begin(s.wall, static_cast<int>(walls), m.relaxation.arms());
  }
  return s;
}

class NetworkKind final : public Kind {
 public:
  const char* block() const override { return "network"; }
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "a spring network around the channel (see [orifices](orifices.md))"; }
  void preset(OrificeType type, OrificeConfig& c) const override { network_preset(type, c); }
  void check(const Scene& s, std::vector<KeyProblem>& out) const override { network_check(s, out); }
  void build(const OrificeConfig& cfg, OrificeModel& m) const override {
    NetworkModel n;
    n.type = m.type;
    n.entry = m.entry;
    n.axis = m.axis;
    build_network(cfg, n);
    m.own = std::move(n);
  }
  void init(const OrificeModel& m, OrificeState& s) const override { s.own = network_state(network_of(m)); }
  bool fits(const OrificeModel& m, const OrificeState& s) const override {
    const NetworkState* st = std::any_cast<NetworkState>(&s.own);
    const NetworkModel& n = network_of(m);
    return st && st->x.size() == n.rest.size() && st->touching.size() == n.wall.size() &&
           st->q_spring.size() == n.springs.size();
  }
  bool has_nodes() const override { return true; }
  std::span<const Vec3> rest_nodes(const OrificeModel& m) const override { return network_of(m).rest; }
  std::span<const Vec3> nodes(const OrificeState& s) const override { return network_of(s).x; }
  Load step(const OrificeModel& m, OrificeState& s, const Shaft& sh, double dt) const override {
    const NetworkModel& n = network_of(m);
    return n.quasi_static ? static_step(n, network_of(s), sh, dt) : network_step(n, network_of(s), sh, dt);
  }
  void relax(const OrificeModel& m, OrificeState& s, const Shaft& sh) const override {
    const NetworkModel& n = network_of(m);
    if (n.quasi_static) static_relax(n, network_of(s), sh);
    else network_relax(n, network_of(s), sh);
  }
  double energy(const OrificeModel& m, const OrificeState& s, const Shaft& sh) const override {
    const NetworkModel& n = network_of(m);
    return n.quasi_static ? static_energy(n, network_of(s)) : network_energy(n, network_of(s), sh);
  }
  // the damped solver's damping and penalties mean nothing to the quasi-static one
  // and its Prony series to the damped one's standard linear solids; a written series
  // replaces the one arm of long_term_ratio and creep_time
  KeyUse key_use(const OrificeConfig& c, std::string_view key) const override {
    using Is = KeyUse::Is;
    const bool series = key == "relaxation_weights" || key == "relaxation_times";
    if (number(c, "solver") != 1) {
      if (series && !list(c, key).empty())
        return {Is::refused,
                "applies with orifice.network.solver = quasi_static only (the damped solver's springs are standard "
                "linear solids: long_term_ratio and creep_time)"};
      return series ? KeyUse{Is::left_out} : KeyUse{};
    }
    for (const char* k : {"relaxation_time", "contact_stiffness", "lateral_damping", "friction_stiffness", "axial_damping"})
      if (key == k)
        return {Is::refused,
                "does not apply with orifice.network.solver = quasi_static (no damping, no penalty springs: its "
                "contacts and friction are constraints; see docs/orifices.md)"};
    const bool written = !list(c, "relaxation_weights").empty() || !list(c, "relaxation_times").empty();
    if (series && !written) return {Is::left_out};  // not written: the one arm below
    if (written && (key == "long_term_ratio" || key == "creep_time"))
      return {Is::refused,
              "does not apply with orifice.network.relaxation_weights and relaxation_times (the Prony series "
              "replaces the one arm of long_term_ratio and creep_time)"};
    return {};
  }
  void drawing(const OrificeModel& m, const std::vector<Vec3>& x, Drawing& d) const override {
    network_drawing(network_of(m), x, d);
  }
  // the springs, then the anchors to their fixed points: the drawing's segments
  void wireframe(const OrificeModel& m, Wireframe& w) const override {
    const NetworkModel& n = network_of(m);
    w.nodes = n.rest.size();
    for (const Spring& sp : n.springs) w.lines.emplace_back(sp.i, sp.j);
    for (std::size_t k = 0; k < n.anchors.size(); ++k) {
      w.fixed.push_back(n.anchors[k].point);
      w.lines.emplace_back(n.anchors[k].i, static_cast<std::int32_t>(n.rest.size() + k));
    }
  }
  bool holds_wrist() const override { return false; }
  bool has_body() const override { return true; }
  const char* body_mesh(OrificeType type) const override { return type == OrificeType::rectal ? "pelvis" : "foam"; }
};

}  // namespace

// The foam jaw, in the body's frame (origin at the channel's middle, +y along it): per
// channel section a foam band on each side from the section's wall radius out to
// outer_radius, and a steel block on each side beyond.
void foam_jaw(const std::vector<std::pair<double, double>>& sections, double outer_radius,
              std::vector<DrawBody::Box>& out) {
  double total = 0.0;
  for (const auto& [length, wall_radius] : sections) total += length;
  const double ro = outer_radius;
  auto place = [&](double x0, double x1, double y0, double y1, double half_z, bool tissue) {
    for (double side : {-1.0, 1.0})
      out.push_back(DrawBody::Box{Vec3(side * 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0),
                                  Vec3(x1 - x0, y1 - y0, 2.0 * half_z), tissue});
  };
  double y = -0.5 * total;
  for (const auto& [length, wall_radius] : sections) {
    if (wall_radius < ro) place(wall_radius, ro, y, y + length, ro, true);
    y += length;
  }
  place(ro, ro + kJawBlock, -0.5 * total, 0.5 * total, ro + 0.25 * kJawBlock, false);
}

double arm_factor_of(const NetworkModel& m, double dt) { return arm_factor(m, dt); }

bool reference_spring_block(const NetworkModel& m, const NetworkState& st, std::size_t k, double a, Mat3& B,
                            bool& plateau) {
  return spring_block(m, st, k, a, B, plateau);
}

bool reference_contact_block(const NetworkModel& m, const NetworkState& st, const Shaft& sh, std::size_t wi,
                             Mat3& B, Vec3& normal) {
  return contact_block(m, st, sh, wi, has_friction(m), B, normal);
}

const Kind& network_kind() {
  static const NetworkKind kind;
  return kind;
}

}  // namespace detail

const NetworkModel& network_of(const OrificeModel& m) { return own_as<NetworkModel>(m.own); }
const NetworkState& network_of(const OrificeState& s) { return own_as<NetworkState>(s.own); }
NetworkState& network_of(OrificeState& s) { return own_as<NetworkState>(s.own); }

OrificeModel network_orifice(NetworkModel n) {
  finish_network(n);
  OrificeModel m;
  m.type = n.type;
  m.kind = &detail::network_kind();
  m.entry = n.entry;
  m.axis = n.axis;
  m.own = std::move(n);
  return m;
}

void finish_network(NetworkModel& m) {
  int reach = 0;
  for (const Spring& sp : m.springs) reach = std::max(reach, std::abs(sp.i - sp.j));
  // rounded up to whole four-lane vectors: the band kernels then run without a
  // remainder loop past the first rows, for a few multiplications by zero
  m.band = (3 * reach + 2 + 3) / 4 * 4;
  m.spring_d0.resize(m.springs.size());
  m.spring_u0.resize(m.springs.size());
  m.spring_across.resize(m.springs.size());
  for (std::size_t k = 0; k < m.springs.size(); ++k) {
    const Spring& sp = m.springs[k];
    m.spring_d0[k] = m.rest[sp.j] - m.rest[sp.i];
    m.spring_u0[k] = m.spring_d0[k] / sp.rest;
    m.spring_across[k] = Mat3::Identity() - m.spring_u0[k] * m.spring_u0[k].transpose();
  }
  if (m.wall_area.size() != m.wall.size()) m.wall_area.resize(m.wall.size(), 1.0);
}

}  // namespace keyhole::orifice
