#include "meshing/gmsh_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <numbers>
#include <set>

#include <gmsh.h>

#include <Eigen/Geometry>

namespace keyhole::meshing {

namespace {

constexpr int kTet4 = 4;  // Gmsh's element type of the 4-node tetrahedron
constexpr int kTri3 = 2;  // and of the 3-node triangle

// Gmsh is one model per process: a session holds it from initialise to finalise, one at
// a time (the lock is the library's constraint, not keyhole's state)
class Session {
 public:
  Session() : lock_(mutex()) {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.Verbosity", 0);
    gmsh::option::setNumber("General.NumThreads", 1);
  }
  ~Session() { gmsh::finalize(); }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
};

std::string quality_text(double q) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", q);
  return b;
}

// The current model's linear tetrahedra: every node (tags to indices), each volume's
// tetrahedra in the region of its first physical group (in tag order), or region 0
// with no physical group at all.
fem::TetMesh extract(bool need_groups) {
  fem::TetMesh m;
  std::vector<std::size_t> tags;
  std::vector<double> xyz, par;
  gmsh::model::mesh::getNodes(tags, xyz, par, -1, -1, false, false);  // every node once
  std::map<std::size_t, std::int32_t> index;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    index[tags[i]] = static_cast<std::int32_t>(i);
    m.x.emplace_back(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  }
  gmsh::vectorpair groups;
  gmsh::model::getPhysicalGroups(groups, 3);
  std::vector<int> group_tags;
  for (const auto& [d, t] : groups) group_tags.push_back(t);
  std::sort(group_tags.begin(), group_tags.end());
  gmsh::vectorpair volumes;
  gmsh::model::getEntities(volumes, 3);
  for (const auto& [dim, tag] : volumes) {
    std::vector<int> phys;
    gmsh::model::getPhysicalGroupsForEntity(dim, tag, phys);
    int region = 0;
    if (!phys.empty()) {
      region = static_cast<int>(std::find(group_tags.begin(), group_tags.end(), phys.front()) - group_tags.begin());
    } else if (need_groups && !group_tags.empty()) {
      throw MeshError("volume " + std::to_string(tag) + " is in no physical group: its tissue has no region");
    }
    std::vector<std::size_t> elems, nodes;
    gmsh::model::mesh::getElementsByType(kTet4, elems, nodes, tag);
    for (std::size_t e = 0; e < elems.size(); ++e) {
      std::array<std::int32_t, 4> t{};
      for (int a = 0; a < 4; ++a) t[static_cast<std::size_t>(a)] = index.at(nodes[4 * e + static_cast<std::size_t>(a)]);
      m.tets.push_back(t);
      m.region.push_back(region);
    }
  }
  if (m.tets.empty()) throw MeshError("no linear tetrahedra (Gmsh element type 4) in the mesh");
  return m;
}

void check(const fem::TetMesh& m) {
  const Quality q = worst_quality(m);
  if (q.worst <= 1e-6)
    throw MeshError(std::string(q.worst < 0 ? "inverted" : "degenerate") + " tetrahedron " + std::to_string(q.at) +
                    " (quality " + quality_text(q.worst) + ", nodes " +
                    std::to_string(m.tets[static_cast<std::size_t>(q.at)][0]) + ", " +
                    std::to_string(m.tets[static_cast<std::size_t>(q.at)][1]) + ", " +
                    std::to_string(m.tets[static_cast<std::size_t>(q.at)][2]) + ", " +
                    std::to_string(m.tets[static_cast<std::size_t>(q.at)][3]) + ")");
}

void open_msh(const std::string& path) {
  try {
    gmsh::open(path);
  } catch (const std::exception& e) {
    throw MeshError(path + ": Gmsh cannot read it (" + e.what() + ")");
  } catch (...) {
    throw MeshError(path + ": Gmsh cannot read it");
  }
}

}  // namespace

Quality worst_quality(const fem::TetMesh& m) {
  Quality q;
  for (std::size_t e = 0; e < m.tets.size(); ++e) {
    const auto& t = m.tets[e];
    const Vec3 p[4] = {m.x[t[0]], m.x[t[1]], m.x[t[2]], m.x[t[3]]};
    double lmax = 0.0;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) lmax = std::max(lmax, (p[a] - p[b]).norm());
    const double v = fem::six_volume(p[0], p[1], p[2], p[3]) / 6.0;
    const double s = lmax > 0.0 ? 6.0 * std::numbers::sqrt2 * v / (lmax * lmax * lmax) : 0.0;
    if (s < q.worst) q = {s, static_cast<std::int64_t>(e)};
  }
  return q;
}

TubeMesh tube(double r_in, double r_out, double length, double angle, double h) {
  if (!(0.0 < r_in && r_in < r_out && length > 0.0 && h > 0.0 && angle > 0.0 && angle <= 2.0 * std::numbers::pi))
    throw MeshError("a tube needs 0 < r_in < r_out, length > 0, 0 < angle <= 2 pi and h > 0");
  Session gmsh_session;
  gmsh::model::add("tube");
  const int outer = gmsh::model::occ::addCylinder(0, 0, 0, 0, 0, length, r_out, -1, angle);
  const int inner = gmsh::model::occ::addCylinder(0, 0, 0, 0, 0, length, r_in, -1, angle);
  gmsh::vectorpair out;
  std::vector<gmsh::vectorpair> map;
  gmsh::model::occ::cut({{3, outer}}, {{3, inner}}, out, map);
  gmsh::model::occ::synchronize();
  gmsh::option::setNumber("Mesh.MeshSizeMax", h);
  gmsh::option::setNumber("Mesh.MeshSizeMin", 0.5 * h);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
  gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 1);
  gmsh::model::mesh::generate(3);
  TubeMesh t;
  t.mesh = extract(false);
  check(t.mesh);
  // the walls' nodes lie on their cylinders (to the geometry's rounding)
  const double tol = 1e-9 * r_out;
  for (std::size_t i = 0; i < t.mesh.x.size(); ++i) {
    const double r = t.mesh.x[i].head<2>().norm();
    if (std::abs(r - r_in) < tol) t.bore.push_back(static_cast<std::int32_t>(i));
    if (std::abs(r - r_out) < tol) t.outer.push_back(static_cast<std::int32_t>(i));
  }
  return t;
}

fem::TetMesh graded_block(const Vec3& size, double h_fine, double h_coarse, double r_fine, double r_coarse) {
  if (!(size.minCoeff() > 0.0 && 0.0 < h_fine && h_fine <= h_coarse && 0.0 <= r_fine && r_fine < r_coarse))
    throw MeshError("a graded block needs a positive size, 0 < h_fine <= h_coarse and 0 <= r_fine < r_coarse");
  Session gmsh_session;
  gmsh::model::add("block");
  gmsh::model::occ::addBox(0, 0, 0, size.x(), size.y(), size.z());
  const int corner = gmsh::model::occ::addPoint(0, 0, size.z(), h_fine);
  gmsh::model::occ::synchronize();
  gmsh::vectorpair out;
  std::vector<gmsh::vectorpair> map;
  gmsh::model::occ::fragment({{3, 1}}, {{0, corner}}, out, map);
  gmsh::model::occ::synchronize();
  // the size field: h_fine near the corner, h_coarse far from it
  const int distance = gmsh::model::mesh::field::add("Distance");
  gmsh::model::mesh::field::setNumbers(distance, "PointsList", {static_cast<double>(corner)});
  const int threshold = gmsh::model::mesh::field::add("Threshold");
  gmsh::model::mesh::field::setNumber(threshold, "InField", distance);
  gmsh::model::mesh::field::setNumber(threshold, "SizeMin", h_fine);
  gmsh::model::mesh::field::setNumber(threshold, "SizeMax", h_coarse);
  gmsh::model::mesh::field::setNumber(threshold, "DistMin", r_fine);
  gmsh::model::mesh::field::setNumber(threshold, "DistMax", r_coarse);
  gmsh::model::mesh::field::setAsBackgroundMesh(threshold);
  gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
  gmsh::model::mesh::generate(3);
  fem::TetMesh m = extract(false);
  check(m);
  return m;
}

fem::TetMesh read_msh(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw MeshError(path + ": no such file");
  Session gmsh_session;
  open_msh(path);
  fem::TetMesh m;
  try {
    m = extract(true);
  } catch (const MeshError& e) {
    throw MeshError(path + ": " + e.what());
  }
  try {
    check(m);
  } catch (const MeshError& e) {
    throw MeshError(path + ": " + e.what());
  }
  return m;
}

void write_msh(const fem::TetMesh& mesh, const std::string& path) {
  Session gmsh_session;
  gmsh::model::add("keyhole");
  int regions = 1;
  for (std::int32_t r : mesh.region) regions = std::max(regions, r + 1);
  std::vector<std::size_t> node_tags(mesh.x.size());
  std::vector<double> xyz;
  for (std::size_t i = 0; i < mesh.x.size(); ++i) {
    node_tags[i] = i + 1;
    xyz.insert(xyz.end(), {mesh.x[i].x(), mesh.x[i].y(), mesh.x[i].z()});
  }
  std::size_t next = 1;
  for (int r = 0; r < regions; ++r) {
    const int v = gmsh::model::addDiscreteEntity(3);
    if (r == 0) gmsh::model::mesh::addNodes(3, v, node_tags, xyz);
    std::vector<std::size_t> elems, nodes;
    for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
      if (mesh.region[e] != r) continue;
      elems.push_back(next++);
      for (std::int32_t i : mesh.tets[e]) nodes.push_back(static_cast<std::size_t>(i) + 1);
    }
    gmsh::model::mesh::addElementsByType(v, kTet4, elems, nodes);
    gmsh::model::addPhysicalGroup(3, {v}, r + 1);
  }
  gmsh::option::setNumber("Mesh.MshFileVersion", 4.1);
  gmsh::write(path);
}

namespace {

// The current model as a tissue mesh: its tetrahedra with their volume groups' tags,
// every surface group's triangles.
TissueMesh tissue_of_model() {
  TissueMesh t;
  {
    // the tetrahedra through extract (regions in the volume groups' tag order), their
    // groups' tags back from the order
    fem::TetMesh m = extract(true);
    check(m);
    gmsh::vectorpair all;
    gmsh::model::getPhysicalGroups(all);
    std::sort(all.begin(), all.end());
    std::vector<int> volume_tags;
    for (const auto& [dim, tag] : all) {
      std::string name;
      gmsh::model::getPhysicalName(dim, tag, name);
      t.groups.push_back({dim, tag, name});
      if (dim == 3) volume_tags.push_back(tag);
    }
    t.x = std::move(m.x);
    t.tets = std::move(m.tets);
    t.tet_group.reserve(m.region.size());
    for (std::int32_t r : m.region)
      t.tet_group.push_back(volume_tags.empty() ? 0 : volume_tags[static_cast<std::size_t>(r)]);
    // node tags to indices, as extract numbered them (every node once, in getNodes' order)
    std::vector<std::size_t> tags;
    std::vector<double> xyz, par;
    gmsh::model::mesh::getNodes(tags, xyz, par, -1, -1, false, false);
    std::map<std::size_t, std::int32_t> index;
    for (std::size_t i = 0; i < tags.size(); ++i) index[tags[i]] = static_cast<std::int32_t>(i);
    std::set<std::array<std::int32_t, 3>> tet_faces;
    for (const auto& q : t.tets)
      for (int f = 0; f < 4; ++f) {
        std::array<std::int32_t, 3> k{q[static_cast<std::size_t>((f + 1) % 4)], q[static_cast<std::size_t>((f + 2) % 4)],
                                      q[static_cast<std::size_t>((f + 3) % 4)]};
        std::sort(k.begin(), k.end());
        tet_faces.insert(k);
      }
    for (const auto& [dim, tag] : all) {
      if (dim != 2) continue;
      std::vector<int> entities;
      gmsh::model::getEntitiesForPhysicalGroup(dim, tag, entities);
      for (int e : entities) {
        std::vector<std::size_t> elems, nodes;
        gmsh::model::mesh::getElementsByType(kTri3, elems, nodes, e);
        for (std::size_t k = 0; k < elems.size(); ++k) {
          std::array<std::int32_t, 3> f{};
          for (std::size_t a = 0; a < 3; ++a) f[a] = index.at(nodes[3 * k + a]);
          std::array<std::int32_t, 3> key = f;
          std::sort(key.begin(), key.end());
          if (!tet_faces.count(key))
            throw MeshError("surface group " + std::to_string(tag) + "'s triangle " + std::to_string(elems[k]) +
                            " is no tetrahedron's face");
          t.faces.push_back(f);
          t.face_group.push_back(tag);
        }
      }
    }
  }
  return t;
}

}  // namespace

TissueMesh read_tissue(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw MeshError(path + ": no such file");
  Session gmsh_session;
  open_msh(path);
  try {
    return tissue_of_model();
  } catch (const MeshError& e) {
    throw MeshError(path + ": " + e.what());
  }
}

TissueMesh prostate_anatomy(const Anatomy& a) {
  if (!(a.h_fine > 0.0 && a.h_fine <= a.h_coarse && a.canal_radius > 0.0 && a.rectum_radius > 0.0 &&
        a.canal_length > 0.0 && a.rectum_length > 0.0 && a.lesion_radius > 0.0))
    throw MeshError("an anatomy needs positive sizes and 0 < h_fine <= h_coarse");
  Session gmsh_session;
  gmsh::model::add("prostate");
  namespace occ = gmsh::model::occ;
  // millimetres (the geometry kernel's tolerances are absolute), the channel along +y
  // from the verge at the origin, anterior +z
  const Vec3 lo = 1e3 * a.block_min, hi = 1e3 * a.block_max;
  const double lc = 1e3 * a.canal_length, lr = 1e3 * a.rectum_length;
  const double rc = 1e3 * a.canal_radius, rr = 1e3 * a.rectum_radius;
  const double tc = 1e3 * a.canal_wall, tr = 1e3 * a.rectum_wall;
  const Vec3 pc = 1e3 * a.prostate_centre, ps = 1e3 * a.prostate_semi_axes, lcen = 1e3 * a.lesion_centre;
  const double lrad = 1e3 * a.lesion_radius;
  const int box = occ::addBox(lo.x(), lo.y(), lo.z(), hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z());
  const int canal = occ::addCylinder(0, 0, 0, 0, lc, 0, rc);
  const int rectum = occ::addCylinder(0, lc, 0, 0, lr, 0, rr);
  const int canal_wall = occ::addCylinder(0, 0, 0, 0, lc, 0, rc + tc);
  const int rectal_wall = occ::addCylinder(0, lc, 0, 0, lr, 0, rr + tr);
  const int prostate = occ::addSphere(pc.x(), pc.y(), pc.z(), 1.0);
  occ::dilate({{3, prostate}}, pc.x(), pc.y(), pc.z(), ps.x(), ps.y(), ps.z());
  const int lesion = occ::addSphere(lcen.x(), lcen.y(), lcen.z(), lrad);
  gmsh::vectorpair out;
  std::vector<gmsh::vectorpair> map;
  // the channel (canal and rectum) cut out of everything, the rest split at every
  // interface so that the regions share their faces
  occ::fuse({{3, canal}}, {{3, rectum}}, out, map);
  const gmsh::vectorpair bore = out;
  occ::cut({{3, box}, {3, canal_wall}, {3, rectal_wall}, {3, prostate}, {3, lesion}}, bore, out, map);
  const gmsh::vectorpair pieces = out;
  occ::fragment(pieces, {}, out, map);
  occ::synchronize();
  // each volume's region: the sleeves by the box they fit in (exact for cylinders),
  // the organs by their centre and volume (the kernel's boxes of their curved faces
  // are loose), the rest fat
  enum { fat = 1, anal_canal, rectal_wall_region, prostate_region, lesion_region };
  std::map<int, std::vector<int>> regions;
  gmsh::vectorpair volumes;
  gmsh::model::getEntities(volumes, 3);
  const double eps = 1e-6 * (hi - lo).maxCoeff();
  const double ellipsoid = 4.0 / 3.0 * std::numbers::pi * ps.prod();
  for (const auto& [dim, tag] : volumes) {
    Eigen::AlignedBox3d b;
    gmsh::model::getBoundingBox(dim, tag, b.min().x(), b.min().y(), b.min().z(), b.max().x(), b.max().y(),
                                b.max().z());
    const auto within = [&](const Vec3& c0, const Vec3& c1) {
      return Eigen::AlignedBox3d(c0 - Vec3::Constant(eps), c1 + Vec3::Constant(eps)).contains(b);
    };
    Vec3 c;
    occ::getCenterOfMass(dim, tag, c.x(), c.y(), c.z());
    double volume = 0.0;
    occ::getMass(dim, tag, volume);
    int region = fat;
    if (within(Vec3(-rc - tc, 0, -rc - tc), Vec3(rc + tc, lc, rc + tc))) region = anal_canal;
    else if (within(Vec3(-rr - tr, lc, -rr - tr), Vec3(rr + tr, lc + lr, rr + tr))) region = rectal_wall_region;
    else if ((c - lcen).norm() < lrad && volume < 1.01 * 4.0 / 3.0 * std::numbers::pi * std::pow(lrad, 3))
      region = lesion_region;
    else if ((c - pc).cwiseQuotient(ps).norm() < 1.0 && volume < 1.01 * ellipsoid) region = prostate_region;
    regions[region].push_back(tag);
  }
  // the boundaries: the channel's surface (what the probe touches), the pelvis (every
  // outer face but the perineum's, y = 0, which is free)
  std::vector<int> channel, pelvis;
  gmsh::vectorpair surfaces;
  gmsh::model::getEntities(surfaces, 2);
  for (const auto& [dim, tag] : surfaces) {
    double x0, y0, z0, x1, y1, z1;
    gmsh::model::getBoundingBox(dim, tag, x0, y0, z0, x1, y1, z1);
    const double reach = std::max(rr, rc) + eps;
    if (x0 > -reach && x1 < reach && z0 > -reach && z1 < reach && y1 <= lc + lr + eps && y1 > eps) {
      channel.push_back(tag);
      continue;
    }
    const auto on = [&](double a0, double a1, double plane) { return std::abs(a0 - plane) < eps && std::abs(a1 - plane) < eps; };
    if (on(x0, x1, lo.x()) || on(x0, x1, hi.x()) || on(z0, z1, lo.z()) || on(z0, z1, hi.z()) || on(y0, y1, hi.y()))
      pelvis.push_back(tag);
  }
  const char* names[] = {"", "perirectal fat", "anal canal", "rectal wall", "prostate", "lesion"};
  for (const auto& [region, tags] : regions) {
    gmsh::model::addPhysicalGroup(3, tags, region);
    gmsh::model::setPhysicalName(3, region, names[region]);
  }
  gmsh::model::addPhysicalGroup(2, pelvis, 1);
  gmsh::model::setPhysicalName(2, 1, "pelvis");
  gmsh::model::addPhysicalGroup(2, channel, 2);
  gmsh::model::setPhysicalName(2, 2, "channel");
  // the size: h_fine on the channel and the prostate, h_lesion on the lesion, each
  // growing to h_coarse 30 mm away (the smallest of the two)
  namespace field = gmsh::model::mesh::field;
  const auto faces_of = [&](int region) {
    std::vector<double> out;
    for (int v : regions[region]) {
      gmsh::vectorpair b;
      gmsh::model::getBoundary({{3, v}}, b, false, false, false);
      for (const auto& [d, t] : b) out.push_back(std::abs(t));
    }
    return out;
  };
  const auto graded = [&](const std::vector<double>& faces, double h) {
    const int dist = field::add("Distance");
    field::setNumbers(dist, "FacesList", faces);  // Gmsh 4.8's name
    const int thr = field::add("Threshold");
    field::setNumber(thr, "InField", dist);
    field::setNumber(thr, "SizeMin", 1e3 * h);
    field::setNumber(thr, "SizeMax", 1e3 * a.h_coarse);
    field::setNumber(thr, "DistMin", 1e3 * h);
    field::setNumber(thr, "DistMax", 30.0);
    return thr;
  };
  std::vector<double> near = faces_of(prostate_region);
  for (int t : channel) near.push_back(t);
  const int smallest = field::add("Min");
  field::setNumbers(smallest, "FieldsList",
                    {static_cast<double>(graded(near, a.h_fine)),
                     static_cast<double>(graded(faces_of(lesion_region), a.h_lesion))});
  field::setAsBackgroundMesh(smallest);
  gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
  gmsh::model::mesh::generate(3);
  TissueMesh t = tissue_of_model();
  // the channel's entry at the scene's verge: the file holds millimetres, placed
  for (Vec3& x : t.x) x += 1e3 * a.entry;
  return t;
}

void write_tissue(const TissueMesh& mesh, const std::string& path) {
  Session gmsh_session;
  gmsh::model::add("keyhole");
  std::vector<std::size_t> node_tags(mesh.x.size());
  std::vector<double> xyz;
  for (std::size_t i = 0; i < mesh.x.size(); ++i) {
    node_tags[i] = i + 1;
    xyz.insert(xyz.end(), {mesh.x[i].x(), mesh.x[i].y(), mesh.x[i].z()});
  }
  const auto name_of = [&](int dim, int tag) {
    for (const TissueMesh::Group& g : mesh.groups)
      if (g.dim == dim && g.tag == tag) return g.name;
    return std::string();
  };
  // each group one discrete entity of its elements (the nodes on the first), its
  // physical group of the same tag and name
  std::size_t next = 1;
  bool first = true;
  const auto write_groups = [&](int dim, int type, const auto& elements, const std::vector<std::int32_t>& group) {
    for (int g : std::set<int>(group.begin(), group.end())) {
      const int entity = gmsh::model::addDiscreteEntity(dim);
      if (first) gmsh::model::mesh::addNodes(dim, entity, node_tags, xyz);
      first = false;
      std::vector<std::size_t> elems, nodes;
      for (std::size_t e = 0; e < elements.size(); ++e) {
        if (group[e] != g) continue;
        elems.push_back(next++);
        for (std::int32_t i : elements[e]) nodes.push_back(static_cast<std::size_t>(i) + 1);
      }
      gmsh::model::mesh::addElementsByType(entity, type, elems, nodes);
      gmsh::model::addPhysicalGroup(dim, {entity}, g);
      if (const std::string n = name_of(dim, g); !n.empty()) gmsh::model::setPhysicalName(dim, g, n);
    }
  };
  write_groups(3, kTet4, mesh.tets, mesh.tet_group);
  write_groups(2, kTri3, mesh.faces, mesh.face_group);
  gmsh::option::setNumber("Mesh.MshFileVersion", 4.1);
  gmsh::write(path);
}

}  // namespace keyhole::meshing
