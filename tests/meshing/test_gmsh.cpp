// Gmsh's meshes: the channel's tube at an element size h, its volume and quality, the
// same mesh every call, a .msh written and read back, a broken file refused with its
// reason; Lamé's cylinder again on the unstructured mesh, and Hertz's indentation on a
// graded block.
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

// Hertz: a rigid sphere of radius R pressed a depth d into an elastic half-space carries
// F = 4/3 E* sqrt(R) d^(3/2), E* = E / (1 - nu^2), over a contact of radius a = sqrt(R d).
// A quarter of a block (symmetric about x = 0 and y = 0, its base held, 15 contact
// radii deep and wide: a half-space to the sphere), graded to h_fine at the sphere; the
// contact frictionless on the top face's nodes near the sphere, solved on the block's
// compliance there (the condensation the continuum tissue's contact takes: exact for
// the linear block). The active set: nodes pressed to the sphere's surface carry a
// push, the others lie below it. The sphere's whole force (four quarters) per depth.
struct Hertz {
  std::vector<double> force;
  std::size_t tets = 0, patch = 0;
};
Hertz hertz(const fem::Material& mat, double R, const std::vector<double>& depths, double h_fine) {
  constexpr double kSize = 0.04, kPatch = 0.0018;  // m
  Hertz out;
  const fem::TetMesh m = graded_block(Vec3(kSize, kSize, kSize), h_fine, 0.006, kPatch, 0.03);
  out.tets = m.tets.size();
  fem::LinearProblem pr = fem::linear_problem(m, mat);
  std::vector<std::int32_t> patch;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const auto k = static_cast<std::int32_t>(i);
    const Vec3& x = m.x[i];
    if (x.z() < 1e-12)
      for (int a = 0; a < 3; ++a) fem::fix(pr, k, a, 0.0);
    if (x.x() < 1e-12) fem::fix(pr, k, 0, 0.0);
    if (x.y() < 1e-12) fem::fix(pr, k, 1, 0.0);
    if (x.z() > kSize - 1e-12 && x.head<2>().norm() < kPatch) patch.push_back(k);
  }
  out.patch = patch.size();
  const Eigen::MatrixXd C = fem::wall_compliance(pr, patch);
  const int w = static_cast<int>(patch.size());
  Eigen::MatrixXd Czz(w, w);  // frictionless: only normal forces, the tangents free
  for (int i = 0; i < w; ++i)
    for (int j = 0; j < w; ++j) Czz(i, j) = C(3 * i + 2, 3 * j + 2);
  // a node's share of the whole contact: one quarter's node counts 4 times, a node on a
  // plane of symmetry twice, the corner's once
  std::vector<double> times(std::size_t(w), 4.0);
  for (int i = 0; i < w; ++i) {
    const Vec3& x = m.x[std::size_t(patch[std::size_t(i)])];
    if (x.x() < 1e-12) times[std::size_t(i)] *= 0.5;
    if (x.y() < 1e-12) times[std::size_t(i)] *= 0.5;
  }
  for (double d : depths) {
    // node i under the sphere (a paraboloid, as Hertz's) must move down by at least g_i
    Eigen::VectorXd g(w);
    for (int i = 0; i < w; ++i) {
      const double r = m.x[std::size_t(patch[std::size_t(i)])].head<2>().norm();
      g(i) = d - r * r / (2.0 * R);
    }
    std::vector<char> on(std::size_t(w), 0);
    for (int i = 0; i < w; ++i) on[std::size_t(i)] = g(i) > 0.0;
    Eigen::VectorXd lam = Eigen::VectorXd::Zero(w);
    for (int round = 0; round < 200; ++round) {
      std::vector<int> A;
      for (int i = 0; i < w; ++i)
        if (on[std::size_t(i)]) A.push_back(i);
      const int na = static_cast<int>(A.size());
      Eigen::MatrixXd M(na, na);
      Eigen::VectorXd b(na);
      for (int a = 0; a < na; ++a) {
        b(a) = -g(A[std::size_t(a)]);
        for (int c = 0; c < na; ++c) M(a, c) = Czz(A[std::size_t(a)], A[std::size_t(c)]);
      }
      const Eigen::VectorXd la = M.llt().solve(b);
      lam.setZero();
      for (int a = 0; a < na; ++a) lam(A[std::size_t(a)]) = la(a);
      const Eigen::VectorXd uz = Czz * lam;
      bool changed = false;
      for (int i = 0; i < w; ++i) {
        const double tol = 1e-9 * d;
        if (on[std::size_t(i)] && lam(i) > 0.0) on[std::size_t(i)] = 0, changed = true;  // pulled: lets go
        else if (!on[std::size_t(i)] && uz(i) > -g(i) + tol) on[std::size_t(i)] = 1, changed = true;  // through
      }
      if (!changed) break;
    }
    double F = 0.0;
    for (int i = 0; i < w; ++i) F -= times[std::size_t(i)] * lam(i);
    out.force.push_back(F);
  }
  return out;
}

TEST(Gmsh, HertzIndentationIsHertzs) {
  const fem::Material mat{3e4, 0.3};
  const double R = 0.01;
  const std::vector<double> d = {0.6e-4, 1e-4, 1.5e-4, 2e-4};
  const Hertz h = hertz(mat, R, d, 0.00008);
  const double Es = mat.E / (1.0 - mat.nu * mat.nu);
  double sx = 0, sy = 0, sxx = 0, sxy = 0, worst = 0;
  for (std::size_t k = 0; k < d.size(); ++k) {
    const double x = std::log(d[k]), y = std::log(h.force[k]);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
    const double law = 4.0 / 3.0 * Es * std::sqrt(R) * std::pow(d[k], 1.5);
    worst = std::max(worst, std::abs(h.force[k] / law - 1.0));
    std::printf("d %.3f mm: F %.4e N, Hertz %.4e N (%+.2f %%), contact radius %.2f mm\n", 1e3 * d[k], h.force[k],
                law, 100 * (h.force[k] / law - 1.0), 1e3 * std::sqrt(R * d[k]));
  }
  const double n = static_cast<double>(d.size());
  const double exponent = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  std::printf("%zu tetrahedra, %zu patch nodes; force-depth exponent %.4f (Hertz 1.5)\n", h.tets, h.patch, exponent);
  EXPECT_NEAR(exponent, 1.5, 0.03 * 1.5);
  EXPECT_LT(worst, 0.05);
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
