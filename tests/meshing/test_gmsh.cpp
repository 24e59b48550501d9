// Gmsh's meshes: the channel's tube at an element size h, its volume and quality, the
// same mesh every call, a .msh written and read back, a broken file refused with its
// reason; and Lamé's cylinder again on the unstructured mesh.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <unistd.h>

#include "fem/linear.hpp"
#include "meshing/gmsh_mesh.hpp"

namespace keyhole::meshing {
namespace {

namespace fs = std::filesystem;

double volume(const fem::TetMesh& m) {
  double v = 0.0;
  for (const auto& t : m.tets) v += fem::six_volume(m.x[t[0]], m.x[t[1]], m.x[t[2]], m.x[t[3]]) / 6.0;
  return v;
}

TEST(Gmsh, TubeAtSizeHFillsItsVolumeAndIsTheSameEveryCall) {
  const double a = 0.009, b = 0.04, L = 0.01;
  const TubeMesh coarse = tube(a, b, L, 2 * std::numbers::pi, 0.006);
  const TubeMesh fine = tube(a, b, L, 2 * std::numbers::pi, 0.003);
  const double exact = std::numbers::pi * (b * b - a * a) * L;
  std::printf("tube %zu / %zu tetrahedra at h = 6 / 3 mm; volume error %.3f %% / %.3f %%; worst quality %.3f / %.3f\n",
              coarse.mesh.tets.size(), fine.mesh.tets.size(), 100 * (volume(coarse.mesh) / exact - 1),
              100 * (volume(fine.mesh) / exact - 1), worst_quality(coarse.mesh).worst, worst_quality(fine.mesh).worst);
  // faceted walls: inside the exact volume, by ~h^2 / r
  EXPECT_LT(std::abs(volume(fine.mesh) / exact - 1), 0.01);
  EXPECT_GT(fine.mesh.tets.size(), 4 * coarse.mesh.tets.size());  // h halved: ~8x
  EXPECT_GT(worst_quality(fine.mesh).worst, 0.05);
  EXPECT_FALSE(fine.bore.empty());
  EXPECT_FALSE(fine.outer.empty());
  // deterministic: the same mesh, to the bit
  const TubeMesh again = tube(a, b, L, 2 * std::numbers::pi, 0.006);
  ASSERT_EQ(again.mesh.x.size(), coarse.mesh.x.size());
  EXPECT_EQ(again.mesh.x, coarse.mesh.x);
  EXPECT_EQ(again.mesh.tets, coarse.mesh.tets);
}

TEST(Gmsh, LamesCylinderOnTheUnstructuredMesh) {
  // a quarter tube, plane strain, as tests/fem's structured one: a = 10, b = 20 mm
  const double a = 0.01, b = 0.02, p = 1e3;
  const fem::Material mat{3e4, 0.3};
  const TubeMesh t = tube(a, b, 0.002, 0.5 * std::numbers::pi, 0.0008);
  const fem::TetMesh& m = t.mesh;
  fem::LinearProblem pr = fem::linear_problem(m, mat);
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const auto k = static_cast<std::int32_t>(i);
    fem::fix(pr, k, 2, 0.0);
    if (std::abs(m.x[i].x()) < 1e-12) fem::fix(pr, k, 0, 0.0);
    if (std::abs(m.x[i].y()) < 1e-12) fem::fix(pr, k, 1, 0.0);
  }
  std::vector<std::array<std::int32_t, 3>> bore;
  for (const auto& f : fem::boundary(m)) {
    bool in = true;
    for (std::int32_t i : f) in = in && std::abs(m.x[i].head<2>().norm() - a) < 1e-9 * b;
    if (in) bore.push_back(f);
  }
  ASSERT_FALSE(bore.empty());
  fem::add_pressure(pr.force, m.x, bore, p);
  const fem::LinearSolution s = fem::solve(pr);
  ASSERT_TRUE(s.ok);
  const auto exact = [&](double r) {
    return (1.0 + mat.nu) * p * a * a / (mat.E * (b * b - a * a)) * ((1.0 - 2.0 * mat.nu) * r + b * b / r);
  };
  double worst = 0.0;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const Eigen::Vector2d x = m.x[i].head<2>();
    worst = std::max(worst, std::abs(s.u[i].head<2>().dot(x.normalized()) - exact(x.norm())));
  }
  std::printf("Lamé on Gmsh's quarter tube (%zu tetrahedra, h = 0.8 mm): largest error of u_r %.3f %% of the bore's\n",
              m.tets.size(), 100 * worst / exact(a));
  EXPECT_LT(worst, 0.01 * exact(a));
}

TEST(Gmsh, MshWrittenReadsBackAndBadFilesAreRefused) {
  const fs::path dir = fs::temp_directory_path() / ("keyhole_msh_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  fem::TetMesh m = fem::box_mesh(Vec3(0.01, 0.01, 0.01), Eigen::Vector3i(2, 2, 2));
  for (std::size_t e = 0; e < m.tets.size(); ++e) m.region[e] = m.x[m.tets[e][0]].z() < 0.005 ? 0 : 1;
  const std::string path = (dir / "box.msh").string();
  write_msh(m, path);
  const fem::TetMesh back = read_msh(path);
  EXPECT_EQ(back.x, m.x);
  EXPECT_EQ(back.tets.size(), m.tets.size());
  EXPECT_EQ(std::count(back.region.begin(), back.region.end(), 1), std::count(m.region.begin(), m.region.end(), 1));
  // an inverted tetrahedron: named with its index
  fem::TetMesh bad = m;
  std::swap(bad.tets[5][2], bad.tets[5][3]);
  write_msh(bad, (dir / "inverted.msh").string());
  try {
    (void)read_msh((dir / "inverted.msh").string());
    ADD_FAILURE() << "an inverted tetrahedron was read";
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("inverted tetrahedron"), std::string::npos) << e.what();
  }
  // not a mesh at all, and no file
  std::ofstream(dir / "junk.msh") << "this is not a mesh\n";
  EXPECT_THROW((void)read_msh((dir / "junk.msh").string()), MeshError);
  EXPECT_THROW((void)read_msh((dir / "none.msh").string()), MeshError);
  EXPECT_THROW((void)tube(0.02, 0.01, 0.01, 1.0, 0.001), MeshError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace keyhole::meshing
