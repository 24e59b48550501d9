// The continuum on the user's own mesh (orifice.fem.mesh): a Gmsh .msh file whose
// volume groups are the regions and whose surface groups are held or touched. The
// built-in channel written as such a file gives the built-in channel's answers; each
// region takes the material the scene gives its group; a mesh or a group the scene
// cannot use is an error at its key. Gmsh reads the files: the Release pass only
// (label release).
//
// The shipped scenes/meshes/foam_channel.msh is the channel at h = 5 mm written by
// channel_as_file below; KEYHOLE_WRITE_MESH=1 writes it again (then the test checks it).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/scene_file.hpp"
#include "meshing/gmsh_mesh.hpp"
#include "orifice/fem_tissue.hpp"
#include "orifice/orifice.hpp"
#include "orifice/probe_answers.hpp"

namespace keyhole {
namespace {

const std::string kShipped = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/meshes/foam_channel.msh";

// The channel as a user's file holds it: its nodes (robot frame, m), its tetrahedra in
// volume group 1 "foam", its boundary triangles on the jaw in surface group 1 "jaw" and
// on the bore in surface group 2 "channel wall".
TissueMesh channel_as_file(const orifice::FemModel& m) {
  TissueMesh t;
  t.x = m.mesh.x;
  t.tets = m.mesh.tets;
  t.tet_group.assign(m.mesh.tets.size(), 1);
  std::vector<char> wall(m.mesh.x.size(), 0);
  for (std::int32_t i : m.wall) wall[std::size_t(i)] = 1;
  for (const auto& f : fem::boundary(m.mesh)) {
    const bool held = m.held[f[0]] && m.held[f[1]] && m.held[f[2]];
    const bool bore = wall[f[0]] && wall[f[1]] && wall[f[2]];
    if (!held && !bore) continue;
    t.faces.push_back(f);
    t.face_group.push_back(held ? 1 : 2);
  }
  t.groups = {{2, 1, "jaw"}, {2, 2, "channel wall"}, {3, 1, "foam"}};
  return t;
}

OrificeConfig channel_config(double h) {
  OrificeConfig c = orifice::default_config(OrificeType::fem);
  orifice::set(c, "element_size", h);
  return c;
}

using probe_answers::Answers;
// held 20 s (10 creep times) in 0.2 s steps; pulled 1 mm
Answers answers(const OrificeConfig& cfg) { return probe_answers::answers(cfg, 100, 0.2, 1); }

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("keyhole_fem_mesh_" + name)).string();
}

// a scene of the continuum on `mesh_file` with the keys `fem` adds to orifice.fem
std::string scene_text(const std::string& mesh_file, const std::string& fem) {
  return "time: {duration: 1, dt: 0.001}\n"
         "orifice:\n  type: fem\n  point: [0.25, 0.20, -0.30]\n"
         "  fem: {mesh: \"" + mesh_file + "\"" + (fem.empty() ? "" : ", " + fem) + "}\n"
         "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n";
}

std::string problems(const std::string& text) {
  try {
    (void)parse_scene(text, "mesh.yaml", {});
  } catch (const SceneError& e) {
    return format_diagnostics(e.diagnostics());
  }
  return "";
}

TEST(FemMesh, TheShippedMeshIsTheChannelAndGivesItsAnswers) {
  const OrificeConfig built_in = channel_config(0.005);
  const orifice::OrificeModel bm = orifice::build_orifice(built_in);
  if (std::getenv("KEYHOLE_WRITE_MESH")) meshing::write_tissue(channel_as_file(orifice::fem_of(bm)), kShipped);
  const Scene s = load_scene(KEYHOLE_SOURCE_DIR "/scenes/orifices/foam_fem_mesh.yaml");
  ASSERT_TRUE(s.orifice.mesh);
  const orifice::OrificeModel um = orifice::build_orifice(s.orifice);
  const orifice::FemModel &b = orifice::fem_of(bm), &u = orifice::fem_of(um);
  ASSERT_TRUE(u.user_mesh);
  // the same nodes (to the file's digits), tetrahedra, held nodes, wall and its areas
  ASSERT_EQ(u.mesh.x.size(), b.mesh.x.size());
  double dx = 0.0;
  for (std::size_t i = 0; i < b.mesh.x.size(); ++i) dx = std::max(dx, (u.mesh.x[i] - b.mesh.x[i]).norm());
  EXPECT_LT(dx, 1e-15);
  EXPECT_EQ(u.mesh.tets, b.mesh.tets);
  EXPECT_EQ(u.held, b.held);
  EXPECT_EQ(u.wall, b.wall);
  ASSERT_EQ(u.wall_area.size(), b.wall_area.size());
  for (std::size_t a = 0; a < b.wall_area.size(); ++a) EXPECT_NEAR(u.wall_area[a], b.wall_area[a], 1e-12 * b.wall_area[a]);
  // and so the probe's answers
  const Answers ab = answers(built_in), au = answers(s.orifice);
  EXPECT_NEAR(au.k0, ab.k0, 1e-9 * ab.k0);
  EXPECT_NEAR(au.k_inf, ab.k_inf, 1e-9 * ab.k_inf);
  EXPECT_NEAR(au.slide, ab.slide, 1e-9 * ab.slide);
}

// The channel split into an inner (group 1) and an outer (group 2) region at radius r_c
// from the axis, written to a file.
std::string split_channel(double r_c) {
  const orifice::OrificeModel bm = orifice::build_orifice(channel_config(0.005));
  const orifice::FemModel& b = orifice::fem_of(bm);
  TissueMesh t = channel_as_file(b);
  for (std::size_t e = 0; e < t.tets.size(); ++e) {
    Vec3 c = Vec3::Zero();
    for (std::int32_t i : t.tets[e]) c += 0.25 * t.x[std::size_t(i)];
    const Vec3 d = c - b.entry;
    const double r = (d - d.dot(b.axis) * b.axis).norm();
    t.tet_group[e] = r < r_c ? 1 : 2;
  }
  t.groups = {{2, 1, "jaw"}, {2, 2, "channel wall"}, {3, 1, "inner"}, {3, 2, "outer"}};
  const std::string path = temp_path("split.msh");
  meshing::write_tissue(t, path);
  return path;
}

OrificeConfig config_of(const std::string& text) { return parse_scene(text, "mesh.yaml", {}).orifice; }

TEST(FemMesh, EachRegionTakesTheMaterialItsGroupIsGiven) {
  const std::string file = split_channel(0.02);
  const std::string groups = "fixed: [1], wall: [2]";
  const auto regions = [&](double e_in, double e_out) {
    return scene_text(file, groups + ", regions: [{group: 1, modulus: " + std::to_string(e_in) +
                                "}, {group: 2, modulus: " + std::to_string(e_out) + "}]");
  };
  const Answers body = answers(config_of(scene_text(file, groups)));
  // each region at the body's modulus: the body
  const Answers same = answers(config_of(regions(30e3, 30e3)));
  EXPECT_NEAR(same.k0, body.k0, 1e-9 * body.k0);
  // both at twice it: every stress doubles with the same displacements (the laws are
  // linear in E at a fixed nu), so the stiffness and the friction's normal forces do
  const Answers twice = answers(config_of(regions(60e3, 60e3)));
  EXPECT_NEAR(twice.k0, 2.0 * body.k0, 1e-6 * body.k0);
  EXPECT_NEAR(twice.k_inf, 2.0 * body.k_inf, 1e-6 * body.k_inf);
  EXPECT_NEAR(twice.slide, 2.0 * body.slide, 1e-4 * body.slide);
  // one region stiffened: strictly between the two (each region carries a share of
  // the strain energy: the annuli 10.5-20 and 20-40 mm about equal ones)
  const Answers inner = answers(config_of(regions(60e3, 30e3)));
  const Answers outer = answers(config_of(regions(30e3, 60e3)));
  EXPECT_GT(inner.k0, 1.2 * body.k0);
  EXPECT_GT(outer.k0, 1.2 * body.k0);
  EXPECT_LT(inner.k0, 0.8 * twice.k0);
  EXPECT_LT(outer.k0, 0.8 * twice.k0);
  std::filesystem::remove(file);
}

TEST(FemMesh, AMeshOrGroupTheSceneCannotUseIsAnErrorAtItsKey) {
  const std::string file = split_channel(0.02);
  const std::string groups = "fixed: [1], wall: [2]";
  const auto expect_problem = [&](const std::string& text, const std::string& what) {
    const std::string p = problems(text);
    EXPECT_NE(p.find(what), std::string::npos) << "expected '" << what << "' in:\n" << p;
  };
  expect_problem(scene_text(temp_path("none.msh"), groups), "no such file");
  expect_problem(scene_text(file, "wall: [2]"), "orifice.fem.fixed: needs orifice.fem.fixed");
  expect_problem(scene_text(file, "fixed: [1]"), "orifice.fem.wall: needs orifice.fem.wall");
  expect_problem(scene_text(file, "fixed: [7], wall: [2]"),
                 "orifice.fem.fixed.0: the mesh has no surface group 7 (its surface groups: 1 (\"jaw\"), 2 "
                 "(\"channel wall\"))");
  expect_problem(scene_text(file, "fixed: [1], wall: [2.5]"), "orifice.fem.wall.0: must be a whole number");
  expect_problem(scene_text(file, groups + ", regions: [{group: 1, modulus: 1000}]"),
                 "orifice.fem.regions: the mesh's volume group 2 (\"outer\") has no material");
  expect_problem(scene_text(file, groups + ", regions: [{group: 3, modulus: 1000}]"),
                 "orifice.fem.regions.0.group: the mesh has no volume group 3 (its volume groups: 1 (\"inner\"), 2 "
                 "(\"outer\"))");
  expect_problem(scene_text(file, groups + ", regions: [{modulus: 1000}]"), "orifice.fem.regions.0: needs `group`");
  expect_problem(scene_text(file, groups + ", element_size: 0.002"),
                 "orifice.fem.element_size: does not apply with orifice.fem.mesh");
  expect_problem(scene_text(file, "fixed: [1], wall: [1]"), "orifice.fem.wall: has no node off the held boundary");
  // the keys that name a mesh's groups mean nothing without one
  expect_problem("time: {duration: 1, dt: 0.001}\norifice: {type: fem, point: [0.25, 0.20, -0.30], fem: {wall: [2]}}\n"
                 "trials: [{name: a, delta_T: [0.01, 0, 0]}]\n",
                 "orifice.fem.wall: only applies with orifice.fem.mesh");
  // a tetrahedron turned inside out: named, with its quality
  TissueMesh t = meshing::read_tissue(file);
  std::swap(t.tets[17][0], t.tets[17][1]);
  const std::string bad = temp_path("inverted.msh");
  meshing::write_tissue(t, bad);
  expect_problem(scene_text(bad, groups), "inverted tetrahedron 17 (quality -");
  // the line of the key
  const std::string p = problems(scene_text(file, "fixed: [7], wall: [2]"));
  EXPECT_EQ(p.rfind("mesh.yaml:5:", 0), 0u) << p;
  std::filesystem::remove(file);
  std::filesystem::remove(bad);
}

TEST(FemMesh, TheResolvedSceneReadsBackTheSame) {
  const Scene s = load_scene(KEYHOLE_SOURCE_DIR "/scenes/orifices/foam_fem_mesh.yaml");
  const std::string r = resolved_yaml_render(s);
  EXPECT_NE(r.find("mesh: \"" + std::filesystem::absolute(kShipped).lexically_normal().string() + "\""),
            std::string::npos)
      << r;
  EXPECT_EQ(r.find("element_size"), std::string::npos) << r;
  const Scene back = parse_scene(r, "/elsewhere/resolved.yaml", {});
  EXPECT_EQ(resolved_yaml_render(back), r);
}

}  // namespace
}  // namespace keyhole

namespace keyhole {
namespace {

// The prostate scene's pelvis: scenes/meshes/prostate.msh is meshing::prostate_anatomy's
// at its defaults, the verge at the scene's orifice.point (KEYHOLE_WRITE_MESH=1 writes
// it again).
const std::string kAnatomy = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/meshes/prostate.msh";
const std::string kProstateScene = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/anatomy/prostate.yaml";

meshing::Anatomy scene_anatomy() {
  meshing::Anatomy a;
  a.entry = Vec3(0.25, 0.22, -0.30);
  return a;
}

TEST(Anatomy, TheShippedMeshIsTheAnatomysAndItsRegionsAreItsOrgans) {
  const meshing::Anatomy a = scene_anatomy();
  const TissueMesh made = meshing::prostate_anatomy(a);
  if (std::getenv("KEYHOLE_WRITE_MESH")) meshing::write_tissue(made, kAnatomy);
  // the file, written again, is the shipped one to the byte
  const std::string again = temp_path("prostate.msh");
  meshing::write_tissue(made, again);
  const auto text = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(text(again), text(kAnatomy)) << "meshing::prostate_anatomy no longer makes " << kAnatomy;
  std::filesystem::remove(again);
  const TissueMesh t = meshing::read_tissue(kAnatomy);
  EXPECT_GE(t.tets.size(), 10000u);
  // each region's volume against its solid's (mm^3): the meshes of curved faces are
  // polygonal, more so the smaller the solid is against h = 5 mm
  std::map<int, double> volume;
  for (std::size_t e = 0; e < t.tets.size(); ++e) {
    const auto& q = t.tets[e];
    volume[t.tet_group[e]] += fem::six_volume(t.x[q[0]], t.x[q[1]], t.x[q[2]], t.x[q[3]]) / 6.0;
  }
  const double pi = std::numbers::pi, mm = 1e3;
  const double lesion = 4.0 / 3.0 * pi * std::pow(mm * a.lesion_radius, 3);
  const double prostate = 4.0 / 3.0 * pi * (mm * a.prostate_semi_axes).prod() - lesion;
  const double canal = pi * (std::pow(mm * (a.canal_radius + a.canal_wall), 2) - std::pow(mm * a.canal_radius, 2)) *
                       mm * a.canal_length;
  const double wall = pi * (std::pow(mm * (a.rectum_radius + a.rectum_wall), 2) - std::pow(mm * a.rectum_radius, 2)) *
                      mm * a.rectum_length;
  const double box = (mm * (a.block_max - a.block_min)).prod();
  const double bore = pi * (std::pow(mm * a.canal_radius, 2) * mm * a.canal_length +
                            std::pow(mm * a.rectum_radius, 2) * mm * a.rectum_length);
  std::printf("volumes (mL): fat %.2f of %.2f, anal canal %.3f of %.3f, rectal wall %.3f of %.3f, prostate %.3f of "
              "%.3f, lesion %.4f of %.4f\n",
              1e-3 * volume[1], 1e-3 * (box - bore - canal - wall - prostate - lesion), 1e-3 * volume[2], 1e-3 * canal,
              1e-3 * volume[3], 1e-3 * wall, 1e-3 * volume[4], 1e-3 * prostate, 1e-3 * volume[5], 1e-3 * lesion);
  EXPECT_NEAR(volume[2], canal, 0.05 * canal);
  EXPECT_NEAR(volume[3], wall, 0.05 * wall);
  EXPECT_NEAR(volume[4], prostate, 0.05 * prostate);
  EXPECT_NEAR(volume[5], lesion, 0.1 * lesion);  // an 8 mm sphere at 2 mm
  EXPECT_NEAR(volume[1] + volume[2] + volume[3] + volume[4] + volume[5], box - bore, 0.01 * (box - bore));
}

TEST(Anatomy, PressingTheRectalWallMovesTheLesion) {
  const Scene s = load_scene(kProstateScene);
  const orifice::OrificeModel m = orifice::build_orifice(s.orifice);
  const orifice::FemModel& f = orifice::fem_of(m);
  // the probe along the channel (its tip 80 mm in), relaxed; then pushed 2 mm anterior
  orifice::Shaft sh;
  sh.W = Vec3(0.25, 0.0, -0.30);
  sh.u = Vec3::UnitY();
  sh.length = 0.30;
  sh.radius = s.instrument.radius;
  orifice::OrificeState st = orifice::initial_state(m);
  orifice::relax(m, st, sh);
  (void)orifice::step(m, st, sh, 1e-3);
  const std::vector<Vec3> before(orifice::nodes(m, st).begin(), orifice::nodes(m, st).end());
  orifice::Shaft pushed = sh;
  pushed.W.z() += 0.002;
  const orifice::Load load = orifice::step(m, st, pushed, 1e-3);
  const std::span<const Vec3> after = orifice::nodes(m, st);
  // the lesion's nodes (region 5's) and the prostate's, their mean displacement
  const auto moved = [&](int tag) {
    const int region = static_cast<int>(std::find(f.region_tags.begin(), f.region_tags.end(), tag) - f.region_tags.begin());
    std::vector<char> in(f.mesh.x.size(), 0);
    for (std::size_t e = 0; e < f.mesh.tets.size(); ++e)
      if (f.mesh.region[e] == region)
        for (std::int32_t i : f.mesh.tets[e]) in[std::size_t(i)] = 1;
    Vec3 d = Vec3::Zero();
    int n = 0;
    for (std::size_t i = 0; i < in.size(); ++i)
      if (in[i]) d += after[i] - before[i], ++n;
    return Vec3(d / n);
  };
  const Vec3 lesion = moved(5), prostate = moved(4), fat = moved(1);
  std::printf("pushed 2 mm anterior (tissue force %.3f N on the probe): the lesion moves [%.3f, %.3f, %.3f] mm, the "
              "prostate [%.3f, %.3f, %.3f] mm, the fat on average %.3f mm anterior\n",
              load.F.z(), 1e3 * lesion.x(), 1e3 * lesion.y(), 1e3 * lesion.z(), 1e3 * prostate.x(), 1e3 * prostate.y(),
              1e3 * prostate.z(), 1e3 * fat.z());
  EXPECT_LT(load.F.z(), 0.0);  // the tissue pushes back
  // the lesion goes with the push, less than the probe, mostly anterior
  EXPECT_GT(lesion.z(), 0.02 * 0.002);
  EXPECT_LT(lesion.z(), 0.002);
  EXPECT_LT(std::abs(lesion.x()), lesion.z());
  EXPECT_LT(std::abs(lesion.y()), lesion.z());
  // the organ nearer the rectum moves more than the fat as a whole
  EXPECT_GT(prostate.z(), fat.z());
}

}  // namespace
}  // namespace keyhole
