// The continuum's kernels (fem/): one element's forces and tangent under each law,
// and what a preload of the `fem` orifice costs on the foam's channel at element
// size h: the tangent factored with the wall last and the wall's compliance from it
// (fem::Tangent), and the warm-started large-deformation equilibrium
// (fem::solve_static from a nearby state).
#include <benchmark/benchmark.h>

#include <cmath>

#include <Eigen/Geometry>

#include "bench_common.hpp"
#include "fem/linear.hpp"
#include "fem/tet.hpp"

namespace keyhole::bench {
namespace {

// the foam's channel as the fem orifice meshes it (orifice.fem's defaults)
constexpr double kWall = 0.0105, kOuter = 0.04, kLength = 0.02;

struct Channel {
  fem::TetMesh mesh;
  fem::LinearProblem p;
  std::vector<fem::Mat12> ke;
  std::vector<std::int32_t> wall;
  std::vector<Vec3> x;  // the wall pushed 0.5 mm out (a probe's squeeze)
};

Channel channel(double h) {
  Channel c;
  c.mesh = fem::channel_mesh(kWall, kOuter, kLength, h);
  c.p = fem::linear_problem(c.mesh, fem::Material{30e3, 0.3});
  c.x = c.mesh.x;
  for (std::size_t i = 0; i < c.mesh.x.size(); ++i) {
    const double r = std::hypot(c.mesh.x[i].x(), c.mesh.x[i].y());
    if (std::abs(r - kOuter) < 1e-9) {
      for (int a = 0; a < 3; ++a) fem::fix(c.p, static_cast<std::int32_t>(i), a, 0.0);
    } else if (std::abs(r - kWall) < 1e-9) {
      c.wall.push_back(static_cast<std::int32_t>(i));
      const Vec3 out = 0.0005 * Vec3(c.mesh.x[i].x() / r, c.mesh.x[i].y() / r, 0.0);
      for (int a = 0; a < 3; ++a) fem::fix(c.p, static_cast<std::int32_t>(i), a, out[a]);
    }
  }
  c.ke = fem::rest_stiffness(c.p);
  return c;
}

void element(benchmark::State& state, fem::Law law) {
  const std::array<Vec3, 4> X{Vec3(0, 0, 0), Vec3(0.002, 0, 0), Vec3(0, 0.002, 0), Vec3(0, 0, 0.002)};
  std::array<Vec3, 4> x = X;
  x[1] += Vec3(2e-4, 1e-4, 0);
  x[3] += Vec3(0, -1e-4, 3e-4);
  const fem::Material m{30e3, 0.3};
  const fem::Mat12 K0 = fem::tet_stiffness(X, m);
  Eigen::Matrix<double, 12, 1> f;
  for (auto _ : state) {
    benchmark::DoNotOptimize(fem::element_forces(law, X, K0, x, m, f));
    fem::Mat12 K = fem::element_tangent(law, X, K0, x, m);
    benchmark::DoNotOptimize(K.data());
    benchmark::DoNotOptimize(f.data());
    x[0].x() += 1e-12;  // not hoisted out of the loop
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_fem_element_corotational(benchmark::State& state) { element(state, fem::Law::corotational); }
void BM_fem_element_neo_hookean(benchmark::State& state) { element(state, fem::Law::neo_hookean); }

// the corotational element's rotation: Newton's polar iteration against the SVD it is
// checked against (a 10 % strain, turned 30 degrees)
void polar(benchmark::State& state, Mat3 (*rotation)(const Mat3&)) {
  Mat3 F = Eigen::AngleAxisd(0.5, Vec3(1, 2, 3).normalized()).toRotationMatrix() *
           (Mat3::Identity() + 0.1 * (Mat3() << 1, 0.3, -0.2, 0.3, -0.5, 0.1, -0.2, 0.1, 0.4).finished());
  for (auto _ : state) {
    Mat3 R = rotation(F);
    benchmark::DoNotOptimize(R.data());
    F(0, 0) += 1e-15;  // not hoisted out of the loop
  }
}
void BM_fem_polar_newton(benchmark::State& state) { polar(state, fem::polar_rotation); }
void BM_fem_polar_svd(benchmark::State& state) { polar(state, fem::polar_rotation_svd); }

// arg: h in 0.1 mm
void BM_fem_tangent(benchmark::State& state) {
  Channel c = channel(1e-4 * static_cast<double>(state.range(0)));
  fem::LinearProblem held = c.p;  // the wall free: what the wall's compliance is of
  for (std::int32_t i : c.wall)
    for (int a = 0; a < 3; ++a) held.fixed[std::size_t(3 * i + a)] = std::nan("");
  for (auto _ : state) {
    const fem::Tangent t(held, fem::Law::neo_hookean, c.ke, c.x, c.wall);
    if (!t.ok()) fail(state, "the tangent is not positive definite");
    Eigen::MatrixXd C = t.compliance();
    benchmark::DoNotOptimize(C.data());
  }
  state.counters["tets"] = static_cast<double>(c.mesh.tets.size());
  state.counters["wall_nodes"] = static_cast<double>(c.wall.size());
}

void BM_fem_static_warm(benchmark::State& state) {
  Channel c = channel(1e-4 * static_cast<double>(state.range(0)));
  const fem::LinearSolution first = fem::solve_static(c.p, fem::Law::neo_hookean, c.ke, 4, 1e-9);
  if (!first.ok) fail(state, "no equilibrium");
  std::vector<Vec3> near(c.mesh.x.size());
  for (std::size_t i = 0; i < near.size(); ++i) near[i] = c.mesh.x[i] + 0.98 * first.u[i];
  for (auto _ : state) {
    const fem::LinearSolution s = fem::solve_static(c.p, fem::Law::neo_hookean, c.ke, 1, 1e-9, &near);
    if (!s.ok) fail(state, "not converged from a nearby state");
    benchmark::DoNotOptimize(s.u.data());
  }
  state.counters["tets"] = static_cast<double>(c.mesh.tets.size());
}

}  // namespace

BENCHMARK(BM_fem_element_corotational);
BENCHMARK(BM_fem_element_neo_hookean);
BENCHMARK(BM_fem_polar_newton);
BENCHMARK(BM_fem_polar_svd);
BENCHMARK(BM_fem_tangent)->ArgName("h_0.1mm")->Arg(50)->Arg(25)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_fem_static_warm)->ArgName("h_0.1mm")->Arg(50)->Arg(25)->Unit(benchmark::kMillisecond);

}  // namespace keyhole::bench
