// The continuum tissue: the foam's channel as linear tetrahedra (fem/), held at the
// jaw, the shaft's contact and friction as constraints on the channel's wall.
//
// The tissue has no mass and no damping: it is quasi-static (its inertia is that of a
// few grams moved by millimetres in seconds, against forces of tenths of a newton).
// It relaxes by one Prony series for the whole body, so about a preloaded rest it is
// one linear viscoelastic solid, condensed onto its wall exactly (contact.hpp). relax
// finds the rest: the large-deformation static equilibrium (corotational or
// neo-Hookean) with the wall nodes the shaft holds on their points of the shaft,
// Newton on a sparse factorisation; there the tangent is factored and the wall's
// compliance taken from it. A step is the contact solve on the wall; the rest of the
// field is one solve with the factor, made when someone reads the nodes. Its keys:
// orifice.fem. See docs/orifices.md.
#include <algorithm>
#include <any>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>
#include <span>
#include <string>

#include <Eigen/Geometry>

#include "core/text.hpp"
#include "orifice/fem_tissue.hpp"
#include "orifice/kinds.hpp"

namespace keyhole::orifice {

namespace detail {
namespace {

constexpr const char* kLaws[] = {"corotational", "neo_hookean"};
constexpr const char* kUnits[] = {"m", "mm"};

// orifice.fem.regions[]: a volume group's material
constexpr ParamSpec kRegionFields[] = {
    {.key = "group", .type = ParamType::integer, .unit = "–", .lo = 0, .hi = 2147483647, .lo_open = false,
     .def = {0}, .doc = "the mesh's volume physical group (its tag)", .required = true},
    {"modulus", ParamType::number, "Pa", 0, 1e9, true, {30e3}, "its Young's modulus E0 (instantaneous)"},
    {"poisson", ParamType::number, "–", 0, 0.45, false, {0.3}, "its Poisson's ratio"},
};

// orifice.fem, in the order the resolved scene writes them
constexpr ParamSpec kKeys[] = {
    {"element_size", ParamType::number, "m", 2e-4, 0.05, false, {0.0025},
     "h, the tetrahedra's size at the channel's wall (radially they grow with the radius, as deep as wide)"},
    {"length", ParamType::number, "m", 0, 1, true, {0.02}, "the channel's length, from the entry inwards"},
    {"wall_radius", ParamType::number, "m", 0, 0.5, true, {0.0105},
     "the channel wall's radius at rest (below `instrument.radius`: the tissue squeezes the probe)",
     "< `outer_radius`"},
    {"outer_radius", ParamType::number, "m", 0, 1, true, {0.04}, "where the tissue is held (the jaw)"},
    {.key = "law", .type = ParamType::choice, .unit = "–", .lo = 0, .hi = 1, .lo_open = false, .def = {1},
     .doc = "`corotational`: Hooke's law in each element's rotated frame; `neo_hookean`: compressible "
            "neo-Hookean (both Hooke's at small strain)",
     .choices = kLaws, .choice_count = 2},
    {"modulus", ParamType::number, "Pa", 0, 1e9, true, {30e3}, "Young's modulus E0 (instantaneous)"},
    {"poisson", ParamType::number, "–", 0, 0.45, false, {0.3},
     "Poisson's ratio (linear tetrahedra lock as it nears 0.5: see docs/orifices.md)"},
    {"long_term_ratio", ParamType::number, "–", 0, 1, true, {0.8}, "E∞ / E0 of the one Maxwell arm (1: no creep)"},
    {"creep_time", ParamType::number, "s", 0, 1e4, true, {2.0}, "relaxation time of that arm"},
    {.key = "relaxation_weights", .type = ParamType::number_list, .unit = "–", .lo = 0, .hi = 1, .lo_open = true,
     .def = {},
     .doc = "the Prony series' arms, each g_i = E_i / E0 (E(t) = E0 (g∞ + Σ g_i exp(−t / τ_i)), g∞ = 1 − Σ g_i); "
            "written, it replaces `long_term_ratio` and `creep_time`",
     .note = "sum < 1; one per time", .max_items = 8},
    {.key = "relaxation_times", .type = ParamType::number_list, .unit = "s", .lo = 0, .hi = 1e4, .lo_open = true,
     .def = {}, .doc = "the arms' relaxation times τ_i", .note = "one per weight", .max_items = 8, .increasing = true},
    {"friction", ParamType::number, "–", 0, 5, false, {0.1}, "μ_k, kinetic Coulomb friction"},
    {"static_friction", ParamType::number, "–", 0, 5, false, {0.15},
     "μ_s, breakaway; with only `friction` written, the larger of this default and `friction`", nullptr, nullptr, 0,
     "friction"},
    {.key = "mesh", .type = ParamType::tet_mesh, .unit = "–", .lo = 0, .hi = 0, .lo_open = false, .def = {},
     .doc = "the tissue as the user's tetrahedral mesh (Gmsh .msh, v4, in the robot frame), relative to the scene: "
            "its volume groups the regions, its surface groups the boundaries; it replaces the channel "
            "(`element_size`, `length`, `wall_radius`, `outer_radius`)"},
    {.key = "mesh_unit", .type = ParamType::choice, .unit = "–", .lo = 0, .hi = 1, .lo_open = false, .def = {0},
     .doc = "the mesh file's length unit", .choices = kUnits, .choice_count = 2},
    {.key = "fixed", .type = ParamType::number_list, .unit = "–", .lo = 0, .hi = 2147483647, .lo_open = false,
     .def = {}, .doc = "the mesh's surface groups held in place (the jaw, the pelvis)",
     .note = "tags of the mesh's surface groups; required with `mesh`", .max_items = 64},
    {.key = "wall", .type = ParamType::number_list, .unit = "–", .lo = 0, .hi = 2147483647, .lo_open = false,
     .def = {}, .doc = "the mesh's surface groups the instrument touches (the channel's wall; their held nodes left out)",
     .note = "tags of the mesh's surface groups; required with `mesh`", .max_items = 64},
    {.key = "regions", .type = ParamType::records, .unit = "–", .lo = 0, .hi = 0, .lo_open = false, .def = {},
     .doc = "each volume group's material (unwritten: every region takes `modulus` and `poisson`); the law and the "
            "Prony series are the body's",
     .fields = kRegionFields, .field_count = std::size(kRegionFields)},
};

// a mesh larger than this is refused, and a wall with more nodes (its dense compliance
// grows as its square: 1 500 nodes take 160 MB)
constexpr double kMaxTets = 200000;
constexpr std::size_t kMaxWallNodes = 1500;

// A user's mesh (orifice.fem.mesh) as the kind reads it: the nodes in metres, the
// regions (the volume groups in tag order), the held and the wall nodes from the
// surface groups named (the wall's held nodes left out), the wall's triangles.
struct UserMesh {
  fem::TetMesh mesh;
  std::vector<int> region_tags;
  std::vector<std::uint8_t> held;
  std::vector<std::int32_t> wall;
  std::vector<std::array<std::int32_t, 3>> wall_faces;
};

bool listed(const std::vector<double>& tags, int tag) {
  return std::find(tags.begin(), tags.end(), static_cast<double>(tag)) != tags.end();
}

UserMesh user_mesh(const OrificeConfig& cfg) {
  const TissueMesh& t = *cfg.mesh;
  UserMesh u;
  const double scale = param_number(values_of(cfg), kKeys, "mesh_unit") == 1 ? 1e-3 : 1.0;
  u.mesh.x.reserve(t.x.size());
  for (const Vec3& x : t.x) u.mesh.x.push_back(scale * x);
  u.mesh.tets = t.tets;
  for (const TissueMesh::Group& g : t.groups)
    if (g.dim == 3) u.region_tags.push_back(g.tag);
  if (u.region_tags.empty()) u.region_tags.push_back(0);  // a file without groups: one region
  u.mesh.region.reserve(t.tets.size());
  for (std::int32_t g : t.tet_group)
    u.mesh.region.push_back(static_cast<std::int32_t>(
        std::find(u.region_tags.begin(), u.region_tags.end(), g) - u.region_tags.begin()));
  const std::vector<double>& fixed = list(cfg, "fixed");
  const std::vector<double>& wall = list(cfg, "wall");
  u.held.assign(t.x.size(), 0);
  for (std::size_t f = 0; f < t.faces.size(); ++f)
    if (listed(fixed, t.face_group[f]))
      for (std::int32_t i : t.faces[f]) u.held[std::size_t(i)] = 1;
  std::vector<std::uint8_t> on_wall(t.x.size(), 0);
  for (std::size_t f = 0; f < t.faces.size(); ++f)
    if (listed(wall, t.face_group[f])) {
      u.wall_faces.push_back(t.faces[f]);
      for (std::int32_t i : t.faces[f]) on_wall[std::size_t(i)] = !u.held[std::size_t(i)];
    }
  for (std::size_t i = 0; i < on_wall.size(); ++i)
    if (on_wall[i]) u.wall.push_back(static_cast<std::int32_t>(i));
  return u;
}

// per region: the material written for its group, else the body's
std::vector<fem::Material> region_materials(const OrificeConfig& cfg, const std::vector<int>& region_tags,
                                            const fem::Material& body) {
  std::vector<fem::Material> out(region_tags.size(), body);
  for (const ParamValues& r : cfg.records) {
    const ParamValues v = values_for(r, kRegionFields);
    const auto at = std::find(region_tags.begin(), region_tags.end(),
                              static_cast<int>(param_number(v, kRegionFields, "group")));
    if (at != region_tags.end())
      out[std::size_t(at - region_tags.begin())] = {param_number(v, kRegionFields, "modulus"),
                                                    param_number(v, kRegionFields, "poisson")};
  }
  return out;
}

struct Shape {
  double h, length, r_in, r_out;
};
Shape shape_of(const ParamValues& v) {
  const auto num = [&](const char* k) { return param_number(v, kKeys, k); };
  return {num("element_size"), num("length"), num("wall_radius"), num("outer_radius")};
}
// the channel mesh's size, without building it (fem::channel_mesh's counts)
double tet_count(const Shape& s) {
  const double n_theta = std::max(8.0, std::ceil(2.0 * std::numbers::pi * s.r_in / s.h - 1e-9));
  const double n_r = std::max(1.0, std::ceil(std::log(s.r_out / s.r_in) / std::log1p(2.0 * std::numbers::pi / n_theta) - 1e-9));
  const double n_z = std::max(1.0, std::ceil(s.length / s.h - 1e-9));
  return 6.0 * n_theta * n_r * n_z;
}

// the problem on the mesh with the jaw held, each region's material (a copy of 3
// numbers a node: nothing beside the solves it is made for)
fem::LinearProblem held_problem(const FemModel& m) {
  fem::LinearProblem p = fem::linear_problem(m.mesh, m.material);
  p.materials = m.materials;
  for (std::size_t i = 0; i < m.held.size(); ++i)
    if (m.held[i])
      for (int a = 0; a < 3; ++a) fem::fix(p, static_cast<std::int32_t>(i), a, 0.0);
  return p;
}

void build_fem(const OrificeConfig& cfg, FemModel& m) {
  const ParamValues v = values_of(cfg);
  const auto num = [&](const char* k) { return param_number(v, kKeys, k); };
  m.material = fem::Material{num("modulus"), num("poisson")};
  m.law = num("law") == 0 ? fem::Law::corotational : fem::Law::neo_hookean;
  m.mu_k = num("friction");
  m.mu_s = num("static_friction");
  m.relaxation = prony_series(num("long_term_ratio"), num("creep_time"), list(cfg, "relaxation_weights"),
                              list(cfg, "relaxation_times"));
  std::vector<std::int32_t> wall_index;
  // the wall's triangles: the user's wall groups', or the channel's boundary faces on
  // its bore
  std::vector<std::array<std::int32_t, 3>> wall_faces;
  if (!cfg.mesh_file.empty()) {
    // the mesh the scene names (read with the scene: without a mesh reader there is
    // nothing to build)
    if (!cfg.mesh) throw std::invalid_argument("orifice.fem.mesh " + cfg.mesh_file + " was not read");
    UserMesh u = user_mesh(cfg);
    m.user_mesh = true;
    m.mesh = std::move(u.mesh);
    m.materials = region_materials(cfg, u.region_tags, m.material);
    m.region_tags = std::move(u.region_tags);
    m.held = std::move(u.held);
    m.wall = std::move(u.wall);
    wall_faces = std::move(u.wall_faces);
    wall_index.assign(m.mesh.x.size(), -1);
    for (std::size_t a = 0; a < m.wall.size(); ++a) wall_index[std::size_t(m.wall[a])] = static_cast<std::int32_t>(a);
  } else {
    const Shape s = shape_of(v);
    m.h = s.h, m.length = s.length, m.wall_radius = s.r_in, m.outer_radius = s.r_out;
    m.materials = {m.material};
    m.region_tags = {0};
    // the tube about z, from the entry inwards: z to the axis, x to the channel's
    // lateral direction
    m.mesh = fem::channel_mesh(s.r_in, s.r_out, s.length, s.h);
    const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), m.axis).toRotationMatrix();
    std::vector<double> radius(m.mesh.x.size());
    for (std::size_t i = 0; i < m.mesh.x.size(); ++i) {
      radius[i] = std::hypot(m.mesh.x[i].x(), m.mesh.x[i].y());
      m.mesh.x[i] = m.entry + R * m.mesh.x[i];
    }
    m.held.assign(m.mesh.x.size(), 0);
    wall_index.assign(m.mesh.x.size(), -1);
    for (std::size_t i = 0; i < m.mesh.x.size(); ++i) {
      if (std::abs(radius[i] - s.r_out) < 1e-9 * s.r_out) m.held[i] = 1;
      if (std::abs(radius[i] - s.r_in) < 1e-9 * s.r_in) {
        wall_index[i] = static_cast<std::int32_t>(m.wall.size());
        m.wall.push_back(static_cast<std::int32_t>(i));
      }
    }
  }
  m.ke = fem::rest_stiffness(held_problem(m));
  const std::vector<std::array<std::int32_t, 3>> surface = fem::boundary(m.mesh);
  if (!m.user_mesh)
    for (const auto& t : surface)
      if (wall_index[t[0]] >= 0 && wall_index[t[1]] >= 0 && wall_index[t[2]] >= 0) wall_faces.push_back(t);
  // each wall node's share of the wall (a third of each wall triangle's area on it;
  // a corner held gives its share to no one)
  m.wall_area.assign(m.wall.size(), 0.0);
  for (const auto& t : wall_faces) {
    const double area = 0.5 * (m.mesh.x[t[1]] - m.mesh.x[t[0]]).cross(m.mesh.x[t[2]] - m.mesh.x[t[0]]).norm();
    for (std::int32_t i : t)
      if (wall_index[i] >= 0) m.wall_area[std::size_t(wall_index[i])] += area / 3.0;
  }
  // the wall's edges and the drawn ones (every surface edge off the held boundary)
  std::map<std::pair<std::int32_t, std::int32_t>, int> seen;
  for (const auto& t : surface) {
    const bool on_wall = wall_index[t[0]] >= 0 && wall_index[t[1]] >= 0 && wall_index[t[2]] >= 0;
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = std::min(t[k], t[(k + 1) % 3]), b = std::max(t[k], t[(k + 1) % 3]);
      if (m.held[a] && m.held[b]) continue;
      if (!seen.emplace(std::make_pair(a, b), 0).second) continue;
      const double rest = (m.mesh.x[b] - m.mesh.x[a]).norm();
      m.edges.emplace_back(a, b);
      m.edge_rest.push_back(rest);
      if (on_wall || (wall_index[a] >= 0 && wall_index[b] >= 0)) {
        m.wall_edges.emplace_back(wall_index[a], wall_index[b]);
        m.wall_edge_rest.push_back(rest);
      }
    }
  }
  // a user's mesh draws its regions too: the edges of the faces between two of them
  // (the organs inside the body)
  if (!m.user_mesh) return;
  std::map<std::array<std::int32_t, 3>, std::int32_t> faces;  // a face seen once: its tetrahedron's region
  for (std::size_t e = 0; e < m.mesh.tets.size(); ++e)
    for (int f = 0; f < 4; ++f) {
      std::array<std::int32_t, 3> k{};
      for (int c = 0; c < 3; ++c) k[std::size_t(c)] = m.mesh.tets[e][std::size_t((f + 1 + c) % 4)];
      std::sort(k.begin(), k.end());
      const auto [at, fresh] = faces.emplace(k, m.mesh.region[e]);
      if (fresh) continue;
      if (at->second != m.mesh.region[e])
        for (int c = 0; c < 3; ++c) {
          const std::int32_t a = k[std::size_t(c)], b = k[std::size_t((c + 1) % 3)];
          const auto edge = std::make_pair(std::min(a, b), std::max(a, b));
          if (!seen.emplace(edge, 0).second) continue;
          m.edges.push_back(edge);
          m.edge_rest.push_back((m.mesh.x[edge.second] - m.mesh.x[edge.first]).norm());
        }
      faces.erase(at);
    }
}

FemState fem_state(const FemModel& m) {
  FemState s;
  s.x = m.mesh.x;
  s.xp = m.mesh.x;
  wall_begin(s.wall, static_cast<int>(m.wall.size()), m.relaxation.arms());
  s.f.assign(3 * m.mesh.x.size(), 0.0);
  s.u.assign(3 * m.mesh.x.size(), 0.0);
  s.x_before = Eigen::VectorXd::Zero(3 * static_cast<Eigen::Index>(m.wall.size()));
  s.wall_nodes = m.wall;
  return s;
}

// Linearises the tissue at st.x, its new preload: the instantaneous tangent's factor
// (the jaw held), the wall's compliance from it and the forces lam_p that hold the
// wall there.
void linearise(const FemModel& m, FemState& st, const Eigen::VectorXd& lam_p) {
  const fem::LinearProblem p = held_problem(m);
  auto t = std::make_shared<fem::Tangent>(p, m.law, m.ke, st.x, m.wall);
  const int w = static_cast<int>(m.wall.size());
  Eigen::VectorXd xp(3 * w);
  for (int a = 0; a < w; ++a) xp.segment<3>(3 * a) = st.x[std::size_t(m.wall[std::size_t(a)])];
  // not reachable for a mesh held at its jaw; keep the step defined all the same: a
  // wall that does not give
  const Eigen::MatrixXd C = t->ok() ? t->compliance() : Eigen::MatrixXd::Zero(3 * w, 3 * w);
  wall_preload(st.wall, C, xp, lam_p);
  st.work.resize(t->scratch());
  st.tangent = std::move(t);
  st.xp = st.x;
  st.preload_energy = m.relaxation.g_inf * fem::strain_energy(p, m.law, m.ke, st.x);
  st.linear = true;
  st.stale = false;
  st.x_before = xp;
  ++st.preloads;
}

// the shaft's point for wall node a, bound
Vec3 bound_point(const FemState& st, int a, const Shaft& sh) { return sh.W + sh.R * st.wall.stick[std::size_t(a)]; }

void recover(const FemState& st);

void fem_relax(const FemModel& m, FemState& st, const Shaft& sh) {
  recover(st);
  const int w = static_cast<int>(m.wall.size());
  Wall& wall = st.wall;
  Eigen::VectorXd lam_p = Eigen::VectorXd::Zero(3 * w);
  std::vector<Vec3> x = st.x;
  for (int round = 0; round < 8; ++round) {
    // the bound nodes on their points (the free ones the shaft has reached bound where
    // they land), the jaw held: the large-deformation equilibrium
    fem::LinearProblem p = held_problem(m);
    for (int a = 0; a < w; ++a) {
      const std::size_t i = std::size_t(m.wall[std::size_t(a)]);
      Vec3 at, nrm;
      double d = 0.0;
      if (wall.bond[std::size_t(a)] == Bond::open && shaft_nearest(sh, x[i], at, nrm, d) && d < sh.radius) {
        wall.bond[std::size_t(a)] = Bond::stuck;
        wall.stick[std::size_t(a)] = sh.R.transpose() * (at + sh.radius * nrm - sh.W);
      }
      if (wall.bond[std::size_t(a)] == Bond::open) continue;
      const Vec3 to = bound_point(st, a, sh) - m.mesh.x[i];
      for (int c = 0; c < 3; ++c) fem::fix(p, static_cast<std::int32_t>(i), c, to[c]);
    }
    // from where the tissue stands (Newton's answer in a few iterations), else in load
    // steps from the rest
    fem::LinearSolution sol = fem::solve_static(p, m.law, m.ke, 1, 1e-9, &x);
    if (!sol.ok) sol = fem::solve_static(p, m.law, m.ke, 4, 1e-9);
    if (!sol.ok) break;  // keeps the last equilibrium (the step stays defined)
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = m.mesh.x[i] + sol.u[i];
    // what holds the bound nodes (the long-term forces); a node the shaft would have
    // to pull goes free, a free one inside the shaft is bound next round
    bool changed = false;
    for (int a = 0; a < w; ++a) {
      const std::size_t i = std::size_t(m.wall[std::size_t(a)]);
      lam_p.segment<3>(3 * a).setZero();
      Vec3 at, nrm;
      double d = 0.0;
      const bool near = shaft_nearest(sh, x[i], at, nrm, d);
      if (wall.bond[std::size_t(a)] == Bond::open) {
        changed = changed || (near && d < sh.radius * (1.0 - 1e-9));
        continue;
      }
      const Vec3 f = m.relaxation.g_inf * sol.reaction[i];
      if (near && f.dot(nrm) < 0.0) {
        wall.bond[std::size_t(a)] = Bond::open;
        changed = true;
        continue;
      }
      lam_p.segment<3>(3 * a) = f;
    }
    if (!changed) break;
  }
  for (int a = 0; a < w; ++a)
    if (wall.bond[std::size_t(a)] == Bond::sliding) wall.bond[std::size_t(a)] = Bond::stuck;
  st.x = x;
  linearise(m, st, lam_p);
}

Load fem_step(const FemModel& m, FemState& st, const Shaft& sh, double dt) {
  if (!st.linear) {
    // never relaxed: linear about where it stands, unloaded
    linearise(m, st, Eigen::VectorXd::Zero(3 * static_cast<Eigen::Index>(m.wall.size())));
  }
  st.x_before = st.wall.x;
  Load load = wall_step(m.relaxation, WallFriction{m.mu_k, m.mu_s}, m.wall_area, st.wall, sh, dt);
  st.stale = true;
  double fastest = 0.0;
  for (Eigen::Index a = 0; a < st.wall.x.size(); a += 3)
    fastest = std::max(fastest, (st.wall.x.segment<3>(a) - st.x_before.segment<3>(a)).squaredNorm());
  load.node_rate = std::sqrt(fastest) / dt;
  for (std::size_t k = 0; k < m.wall_edges.size(); ++k) {
    const auto [a, b] = m.wall_edges[k];
    const double len = (st.wall.x.segment<3>(3 * b) - st.wall.x.segment<3>(3 * a)).norm();
    load.peak_strain = std::max(load.peak_strain, std::abs(len - m.wall_edge_rest[k]) / m.wall_edge_rest[k]);
  }
  return load;
}

// every node from the wall's state: x = xp + K^-1 (y_u on the wall's unknowns)
void recover(const FemState& st) {
  if (!st.stale || !st.tangent) return;
  std::fill(st.f.begin(), st.f.end(), 0.0);
  for (std::size_t a = 0; a < st.wall_nodes.size(); ++a)
    for (int r = 0; r < 3; ++r)
      st.f[std::size_t(3 * st.wall_nodes[a] + r)] = st.wall.y_u(3 * static_cast<Eigen::Index>(a) + r);
  st.tangent->solve(st.f, st.u, st.work);
  for (std::size_t i = 0; i < st.x.size(); ++i)
    st.x[i] = st.xp[i] + Vec3(st.u[3 * i], st.u[3 * i + 1], st.u[3 * i + 2]);
  // the wall nodes where the contact solve put them (the solve agrees to rounding)
  for (std::size_t a = 0; a < st.wall_nodes.size(); ++a)
    st.x[std::size_t(st.wall_nodes[a])] = st.wall.x.segment<3>(3 * static_cast<Eigen::Index>(a));
  st.stale = false;
}

double fem_energy(const FemModel& m, const FemState& st) {
  if (st.linear) return st.preload_energy + wall_energy(m.relaxation, st.wall);
  return m.relaxation.g_inf * fem::strain_energy(held_problem(m), m.law, m.ke, st.x);
}

// a group as messages name it: 3 ("prostate")
std::string group_text(const TissueMesh::Group& g) {
  return std::to_string(g.tag) + (g.name.empty() ? "" : " (\"" + g.name + "\")");
}
std::string groups_of(const TissueMesh& t, int dim) {
  std::string list;
  for (const TissueMesh::Group& g : t.groups)
    if (g.dim == dim) list += (list.empty() ? "" : ", ") + group_text(g);
  return list.empty() ? "none" : list;
}

// The user's mesh against the keys that name its groups: each tag a group of the
// mesh's, a material for every region once regions are given, something held, a wall,
// sizes a scene may have.
void mesh_check(const OrificeConfig& c, std::vector<KeyProblem>& out) {
  const std::string base = "orifice.fem.";
  for (const char* key : {"fixed", "wall"})
    if (list(c, key).empty())
      out.push_back({{base + "mesh"}, std::string("needs orifice.fem.") + key + ": the mesh's surface groups " +
                                           (std::string_view(key) == "fixed" ? "held in place" : "the instrument touches"),
                     base + key});
  if (!c.mesh) return;  // not read (a parse without a mesh reader): nothing to check it against
  const TissueMesh& t = *c.mesh;
  const auto has = [&](int dim, double tag) {
    return std::any_of(t.groups.begin(), t.groups.end(), [&](const TissueMesh::Group& g) {
      return g.dim == dim && static_cast<double>(g.tag) == tag;
    });
  };
  bool ok = true;
  for (const char* key : {"fixed", "wall"}) {
    const std::vector<double>& tags = list(c, key);
    for (std::size_t k = 0; k < tags.size(); ++k) {
      const std::string at = base + key + "." + std::to_string(k);
      if (tags[k] != std::floor(tags[k])) {
        out.push_back({{at}, "must be a whole number, a surface group's tag (got " + shortest(tags[k]) + ")", {}});
        ok = false;
      } else if (!has(2, tags[k])) {
        out.push_back({{at}, "the mesh has no surface group " + shortest(tags[k]) + " (its surface groups: " +
                                 groups_of(t, 2) + ")", {}});
        ok = false;
      }
    }
  }
  std::vector<int> given;
  for (std::size_t k = 0; k < c.records.size(); ++k) {
    const ParamValues r = values_for(c.records[k], kRegionFields);
    const std::string at = base + "regions." + std::to_string(k);
    const double g = param_number(r, kRegionFields, "group");
    if (!param_written(r, kRegionFields, "group")) {
      out.push_back({{at}, "needs `group`: the mesh's volume group it gives the material of", {}});
      ok = false;
    } else if (!has(3, g)) {
      out.push_back({{at + ".group", at}, "the mesh has no volume group " + shortest(g) + " (its volume groups: " +
                                              groups_of(t, 3) + ")", {}});
      ok = false;
    } else if (std::find(given.begin(), given.end(), static_cast<int>(g)) != given.end()) {
      out.push_back({{at + ".group", at}, "gives volume group " + shortest(g) + " a second material", {}});
      ok = false;
    } else {
      given.push_back(static_cast<int>(g));
    }
  }
  if (!c.records.empty())
    for (const TissueMesh::Group& g : t.groups)
      if (g.dim == 3 && std::find(given.begin(), given.end(), g.tag) == given.end()) {
        out.push_back({{base + "regions"}, "the mesh's volume group " + group_text(g) + " has no material", {}});
        ok = false;
      }
  if (static_cast<double>(t.tets.size()) > kMaxTets)
    out.push_back({{base + "mesh"}, "has " + std::to_string(t.tets.size()) + " tetrahedra, more than the " +
                                        shortest(kMaxTets) + " a scene may have", {}});
  if (!ok || list(c, "fixed").empty() || list(c, "wall").empty()) return;
  const UserMesh u = user_mesh(c);
  if (std::none_of(u.held.begin(), u.held.end(), [](std::uint8_t h) { return h != 0; }))
    out.push_back({{base + "fixed"}, "holds no node (its groups have no triangles): the tissue would float", {}});
  if (u.wall.empty())
    out.push_back({{base + "wall"}, "has no node off the held boundary: the instrument touches nothing", {}});
  else if (u.wall.size() > kMaxWallNodes)
    out.push_back({{base + "wall"}, "has " + std::to_string(u.wall.size()) + " nodes, more than the " +
                                        std::to_string(kMaxWallNodes) +
                                        " a wall may have (its compliance is dense): name only where the "
                                        "instrument goes",
                   {}});
}

void fem_check(const Scene& s, std::vector<KeyProblem>& out) {
  prony_check("orifice.fem", list(s.orifice, "relaxation_weights"), list(s.orifice, "relaxation_times"), out);
  if (!s.orifice.mesh_file.empty()) {
    mesh_check(s.orifice, out);
    return;
  }
  const Shape sh = shape_of(values_of(s.orifice));
  if (!(sh.r_in < sh.r_out)) {
    out.push_back({{"orifice.fem.wall_radius", "orifice.fem.outer_radius"},
                   "must be < orifice.fem.outer_radius = " + shortest(sh.r_out), {}});
    return;
  }
  if (const double n = tet_count(sh); n > kMaxTets)
    out.push_back({{"orifice.fem.element_size"},
                   "meshes the channel into " + shortest(std::round(n)) + " tetrahedra, more than the " +
                       shortest(kMaxTets) + " a scene may have: make it larger",
                   {}});
}

class FemKind final : public Kind {
 public:
  const char* block() const override { return "fem"; }
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override {
    return "the foam's channel, or the user's tetrahedral mesh, as finite elements (linear tetrahedra), "
           "quasi-static, contact and friction as constraints (see [orifices](orifices.md))";
  }
  // the foam's band (network's foam type: the same channel, jaw and material)
  void preset(OrificeType, OrificeConfig& c) const override { c.point = Vec3(0.25, 0.20, -0.30); }
  void check(const Scene& s, std::vector<KeyProblem>& out) const override { fem_check(s, out); }
  KeyUse key_use(const OrificeConfig& c, std::string_view key) const override {
    using Is = KeyUse::Is;
    const bool channel = key == "element_size" || key == "length" || key == "wall_radius" || key == "outer_radius";
    const bool of_mesh = key == "mesh_unit" || key == "fixed" || key == "wall" || key == "regions";
    if (!c.mesh_file.empty() && channel)
      return {Is::refused, "does not apply with orifice.fem.mesh (the mesh file gives the tissue's shape)"};
    if (c.mesh_file.empty() && of_mesh) {
      if (key == "mesh_unit") return {Is::refused, "only applies with orifice.fem.mesh (the mesh file's unit)"};
      const bool written = key == "regions" ? !c.records.empty() : !list(c, key).empty();
      return {written ? Is::refused : Is::left_out, "only applies with orifice.fem.mesh (it names the mesh's groups)"};
    }
    if ((key == "fixed" || key == "wall") && list(c, key).empty()) return {Is::left_out};
    const bool series = key == "relaxation_weights" || key == "relaxation_times";
    const bool written = !list(c, "relaxation_weights").empty() || !list(c, "relaxation_times").empty();
    if (series && !written) return {Is::left_out};
    if (written && (key == "long_term_ratio" || key == "creep_time"))
      return {Is::refused,
              "does not apply with orifice.fem.relaxation_weights and relaxation_times (the Prony series replaces "
              "the one arm of long_term_ratio and creep_time)"};
    return {};
  }
  void build(const OrificeConfig& cfg, OrificeModel& m) const override {
    FemModel n;
    n.entry = m.entry;
    n.axis = m.axis;
    build_fem(cfg, n);
    m.own = std::move(n);
  }
  void init(const OrificeModel& m, OrificeState& s) const override { s.own = fem_state(fem_of(m)); }
  bool fits(const OrificeModel& m, const OrificeState& s) const override {
    const FemState* st = std::any_cast<FemState>(&s.own);
    return st && st->x.size() == fem_of(m).mesh.x.size() && st->wall.w == static_cast<int>(fem_of(m).wall.size());
  }
  bool has_nodes() const override { return true; }
  std::span<const Vec3> rest_nodes(const OrificeModel& m) const override { return fem_of(m).mesh.x; }
  std::span<const Vec3> nodes(const OrificeState& s) const override {
    const FemState& st = fem_of(s);
    recover(st);
    return st.x;
  }
  bool has_elements() const override { return true; }
  bool locate(const OrificeModel& om, std::span<const Vec3> x, const Vec3& p, std::array<int, 4>& nodes,
              std::array<double, 4>& weights) const override {
    // the tetrahedron whose least barycentric coordinate of p is largest: the one that
    // holds p (>= 0), else the nearest by that measure
    const fem::TetMesh& mesh = fem_of(om).mesh;
    if (x.size() != mesh.x.size() || mesh.tets.empty()) return false;
    double best = -std::numeric_limits<double>::infinity();
    for (const auto& t : mesh.tets) {
      const Vec3 &a = x[std::size_t(t[0])], &b = x[std::size_t(t[1])], &c = x[std::size_t(t[2])],
                 &d = x[std::size_t(t[3])];
      const double v = fem::six_volume(a, b, c, d);
      if (!(v > 0.0)) continue;
      const std::array<double, 4> w{fem::six_volume(p, b, c, d) / v, fem::six_volume(a, p, c, d) / v,
                                    fem::six_volume(a, b, p, d) / v, fem::six_volume(a, b, c, p) / v};
      const double least = *std::min_element(w.begin(), w.end());
      if (!(least > best)) continue;
      best = least;
      weights = w;
      for (std::size_t k = 0; k < 4; ++k) nodes[k] = t[k];
    }
    return best > -std::numeric_limits<double>::infinity();
  }
  Load step(const OrificeModel& m, OrificeState& s, const Shaft& sh, double dt) const override {
    return fem_step(fem_of(m), fem_of(s), sh, dt);
  }
  void relax(const OrificeModel& m, OrificeState& s, const Shaft& sh) const override {
    fem_relax(fem_of(m), fem_of(s), sh);
  }
  double energy(const OrificeModel& m, const OrificeState& s, const Shaft&) const override {
    return fem_energy(fem_of(m), fem_of(s));
  }
  void drawing(const OrificeModel& om, const std::vector<Vec3>& x, Drawing& d) const override {
    const FemModel& m = fem_of(om);
    if (m.user_mesh) {
      // the user's tissue has no built-in body: its surface is the drawing
      d.body.mesh.clear();
    } else {
      d.body.mesh = body_mesh(om.type);
    d.body.pose = Iso3::Identity();
    d.body.pose.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitY(), m.axis).toRotationMatrix();
    d.body.pose.translation() = m.entry + 0.5 * m.length * m.axis;
    d.body.holding_radius = m.outer_radius;
    foam_jaw({{m.length, m.wall_radius}}, m.outer_radius, d.body.boxes);
    }
    if (x.size() != m.mesh.x.size()) return;
    d.segments.reserve(m.edges.size());
    for (std::size_t k = 0; k < m.edges.size(); ++k) {
      const Vec3& a = x[std::size_t(m.edges[k].first)];
      const Vec3& b = x[std::size_t(m.edges[k].second)];
      d.segments.push_back(DrawSegment{a, b, ((b - a).norm() - m.edge_rest[k]) / m.edge_rest[k], true});
    }
  }
  void wireframe(const OrificeModel& m, Wireframe& w) const override {
    const FemModel& n = fem_of(m);
    w.nodes = n.mesh.x.size();
    for (const auto& e : n.edges) w.lines.push_back(e);
  }
  bool holds_wrist() const override { return false; }
  bool has_body() const override { return true; }
  const char* body_mesh(OrificeType) const override { return "foam"; }
};

}  // namespace

const Kind& fem_kind() {
  static const FemKind kind;
  return kind;
}

}  // namespace detail

const FemModel& fem_of(const OrificeModel& m) { return own_as<FemModel>(m.own); }
const FemState& fem_of(const OrificeState& s) { return own_as<FemState>(s.own); }
FemState& fem_of(OrificeState& s) { return own_as<FemState>(s.own); }

}  // namespace keyhole::orifice
