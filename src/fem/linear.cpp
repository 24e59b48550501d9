#include "fem/linear.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

namespace keyhole::fem {

LinearProblem linear_problem(const TetMesh& mesh, const Material& m) {
  LinearProblem p;
  p.mesh = &mesh;
  int regions = 1;
  for (std::int32_t r : mesh.region) regions = std::max(regions, r + 1);
  p.materials.assign(static_cast<std::size_t>(regions), m);
  p.fixed.assign(3 * mesh.x.size(), std::numeric_limits<double>::quiet_NaN());
  p.force.assign(3 * mesh.x.size(), 0.0);
  return p;
}

void fix(LinearProblem& p, std::int32_t i, int axis, double value) {
  p.fixed[static_cast<std::size_t>(3 * i + axis)] = value;
}

namespace {

using Factor = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>>;

// The free unknowns numbered in order (-1: prescribed); their count in nf.
std::vector<int> free_unknowns(const LinearProblem& p, int& nf) {
  std::vector<int> free(p.fixed.size(), -1);
  nf = 0;
  for (std::size_t d = 0; d < p.fixed.size(); ++d)
    if (std::isnan(p.fixed[d])) free[d] = nf++;
  return free;
}

// unknown a (0..11) of tetrahedron t
inline std::size_t unknown(const std::array<std::int32_t, 4>& t, int a) {
  return static_cast<std::size_t>(3 * t[static_cast<std::size_t>(a / 3)] + a % 3);
}

// The element matrices ke(e) summed on the free unknowns.
template <class ElementMatrix>
Eigen::SparseMatrix<double> assemble_free(const TetMesh& mesh, const std::vector<int>& free, int nf, ElementMatrix ke) {
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(mesh.tets.size() * 144);
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const Mat12 k = ke(e);
    const auto& t = mesh.tets[e];
    for (int a = 0; a < 12; ++a) {
      const int fa = free[unknown(t, a)];
      if (fa < 0) continue;
      for (int b = 0; b < 12; ++b)
        if (const int fb = free[unknown(t, b)]; fb >= 0) entries.emplace_back(fa, fb, k(a, b));
    }
  }
  Eigen::SparseMatrix<double> K(nf, nf);
  K.setFromTriplets(entries.begin(), entries.end());
  return K;
}

// K v over every unknown, element by element
std::vector<double> apply(const TetMesh& mesh, const std::vector<Mat12>& ke, const std::vector<double>& v) {
  std::vector<double> out(v.size(), 0.0);
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const auto& t = mesh.tets[e];
    Eigen::Matrix<double, 12, 1> ve;
    for (int a = 0; a < 12; ++a) ve[a] = v[unknown(t, a)];
    const Eigen::Matrix<double, 12, 1> fe = ke[e] * ve;
    for (int a = 0; a < 12; ++a) out[unknown(t, a)] += fe[a];
  }
  return out;
}

std::vector<Mat12> hooke_elements(const LinearProblem& p) {
  const TetMesh& mesh = *p.mesh;
  std::vector<Mat12> ke(mesh.tets.size());
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const auto& t = mesh.tets[e];
    ke[e] = tet_stiffness({mesh.x[t[0]], mesh.x[t[1]], mesh.x[t[2]], mesh.x[t[3]]},
                          p.materials[static_cast<std::size_t>(mesh.region[e])]);
  }
  return ke;
}

}  // namespace

Eigen::MatrixXd wall_compliance(const LinearProblem& p, const std::vector<std::int32_t>& wall) {
  int nf = 0;
  const std::vector<int> free = free_unknowns(p, nf);
  const std::vector<Mat12> ke = hooke_elements(p);
  const Factor ldlt(assemble_free(*p.mesh, free, nf, [&](std::size_t e) { return ke[e]; }));
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return {};
  const int w = static_cast<int>(wall.size());
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(3 * w, 3 * w);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(nf);
  for (int j = 0; j < 3 * w; ++j) {
    const int fj = free[3 * static_cast<std::size_t>(wall[static_cast<std::size_t>(j / 3)]) + static_cast<std::size_t>(j % 3)];
    if (fj < 0) continue;  // a held coordinate does not move
    e.setZero();
    e[fj] = 1.0;
    const Eigen::VectorXd y = ldlt.solve(e);
    for (int i = 0; i < 3 * w; ++i) {
      const int fi = free[3 * static_cast<std::size_t>(wall[static_cast<std::size_t>(i / 3)]) + static_cast<std::size_t>(i % 3)];
      C(i, j) = fi >= 0 ? y[fi] : 0.0;
    }
  }
  return C;
}

LinearSolution solve(const LinearProblem& p) {
  const TetMesh& mesh = *p.mesh;
  int nf = 0;
  const std::vector<int> free = free_unknowns(p, nf);
  const std::vector<Mat12> ke = hooke_elements(p);
  const Factor ldlt(assemble_free(mesh, free, nf, [&](std::size_t e) { return ke[e]; }));
  LinearSolution s;
  s.u.assign(mesh.x.size(), Vec3::Zero());
  s.reaction.assign(mesh.x.size(), Vec3::Zero());
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return s;
  // the prescribed displacements move to the right-hand side: f - K u_p
  std::vector<double> u(p.fixed.size(), 0.0);
  for (std::size_t d = 0; d < u.size(); ++d)
    if (free[d] < 0) u[d] = p.fixed[d];
  const std::vector<double> Kup = apply(mesh, ke, u);
  Eigen::VectorXd rhs(nf);
  for (std::size_t d = 0; d < u.size(); ++d)
    if (free[d] >= 0) rhs[free[d]] = p.force[d] - Kup[d];
  const Eigen::VectorXd y = ldlt.solve(rhs);
  for (std::size_t d = 0; d < u.size(); ++d)
    if (free[d] >= 0) u[d] = y[free[d]];
  // reactions: K u - f at the prescribed unknowns
  const std::vector<double> Ku = apply(mesh, ke, u);
  for (std::size_t d = 0; d < u.size(); ++d) {
    s.u[d / 3][static_cast<int>(d % 3)] = u[d];
    if (free[d] < 0) s.reaction[d / 3][static_cast<int>(d % 3)] = Ku[d] - p.force[d];
  }
  s.ok = true;
  return s;
}

LinearSolution solve_neo_hookean(const LinearProblem& p, int steps, double tolerance) {
  const TetMesh& mesh = *p.mesh;
  const int n = static_cast<int>(3 * mesh.x.size());
  int nf = 0;
  const std::vector<int> free = free_unknowns(p, nf);
  std::vector<Vec3> x = mesh.x;
  const auto corners = [&](const std::array<std::int32_t, 4>& t, const std::vector<Vec3>& at) {
    return std::array<Vec3, 4>{at[t[0]], at[t[1]], at[t[2]], at[t[3]]};
  };
  const auto material = [&](std::size_t e) { return p.materials[static_cast<std::size_t>(mesh.region[e])]; };
  // the internal forces at x, 3 per node; false when an element is inverted
  const auto internal = [&](const std::vector<Vec3>& at, std::vector<double>& f) {
    std::fill(f.begin(), f.end(), 0.0);
    for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
      const auto& t = mesh.tets[e];
      const std::array<Vec3, 4> xe = corners(t, at);
      if (!(six_volume(xe[0], xe[1], xe[2], xe[3]) > 0.0)) return false;
      const Eigen::Matrix<double, 12, 1> fe = neo_hookean_forces(corners(t, mesh.x), xe, material(e));
      for (int a = 0; a < 12; ++a) f[unknown(t, a)] += fe[a];
    }
    return true;
  };
  LinearSolution s;
  std::vector<double> f(static_cast<std::size_t>(n));
  double scale = 0.0;
  for (double v : p.force) scale = std::max(scale, std::abs(v));
  for (int step = 1; step <= steps; ++step) {
    const double load = static_cast<double>(step) / steps;
    for (int d = 0; d < n; ++d)
      if (free[static_cast<std::size_t>(d)] < 0)
        x[static_cast<std::size_t>(d / 3)][d % 3] = mesh.x[static_cast<std::size_t>(d / 3)][d % 3] + load * p.fixed[static_cast<std::size_t>(d)];
    bool converged = false;
    for (int it = 0; it < 40 && !converged; ++it) {
      if (!internal(x, f)) return s;
      Eigen::VectorXd r(nf);
      double worst = 0.0;
      for (int d = 0; d < n; ++d) {
        const int fd = free[static_cast<std::size_t>(d)];
        if (fd < 0) continue;
        r[fd] = f[static_cast<std::size_t>(d)] + load * p.force[static_cast<std::size_t>(d)];
        worst = std::max(worst, std::abs(r[fd]));
      }
      for (int d = 0; d < n; ++d) scale = std::max(scale, std::abs(f[static_cast<std::size_t>(d)]));
      if (worst <= tolerance * std::max(scale, 1e-300)) {
        converged = true;
        break;
      }
      const Eigen::SparseMatrix<double> K = assemble_free(mesh, free, nf, [&](std::size_t e) {
        return neo_hookean_tangent(corners(mesh.tets[e], mesh.x), corners(mesh.tets[e], x), material(e));
      });
      const Factor ldlt(K);
      if (ldlt.info() != Eigen::Success) return s;
      const Eigen::VectorXd du = ldlt.solve(r);
      // K du = r (r the out-of-balance force): step along du, halved while an element
      // would invert
      for (double a = 1.0; a > 1e-3; a *= 0.5) {
        std::vector<Vec3> trial = x;
        for (int d = 0; d < n; ++d) {
          const int fd = free[static_cast<std::size_t>(d)];
          if (fd >= 0) trial[static_cast<std::size_t>(d / 3)][d % 3] += a * du[fd];
        }
        if (internal(trial, f)) {
          x = trial;
          break;
        }
      }
    }
    if (!converged) return s;
  }
  s.u.resize(mesh.x.size());
  s.reaction.assign(mesh.x.size(), Vec3::Zero());
  for (std::size_t i = 0; i < mesh.x.size(); ++i) s.u[i] = x[i] - mesh.x[i];
  internal(x, f);
  // the reaction: what holds a prescribed coordinate, -(internal + applied)
  for (int d = 0; d < n; ++d)
    if (free[static_cast<std::size_t>(d)] < 0)
      s.reaction[static_cast<std::size_t>(d / 3)][d % 3] = -(f[static_cast<std::size_t>(d)] + p.force[static_cast<std::size_t>(d)]);
  s.ok = true;
  return s;
}

void add_pressure(std::vector<double>& force, const std::vector<Vec3>& x,
                  const std::vector<std::array<std::int32_t, 3>>& triangles, double p) {
  for (const auto& t : triangles) {
    // half the cross product is the outward area vector: the pressure pushes against it
    const Vec3 f = -p * 0.5 * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]) / 3.0;
    for (std::int32_t i : t)
      for (int a = 0; a < 3; ++a) force[static_cast<std::size_t>(3 * i + a)] += f[a];
  }
}

std::vector<std::array<std::int32_t, 3>> boundary(const TetMesh& mesh) {
  // a face seen once is on the boundary; its orientation as the tetrahedron has it,
  // turned outward (the fourth corner behind it)
  std::map<std::array<std::int32_t, 3>, std::pair<int, std::array<std::int32_t, 3>>> seen;
  constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  for (const auto& t : mesh.tets)
    for (const auto& f : kFaces) {
      std::array<std::int32_t, 3> tri{t[static_cast<std::size_t>(f[0])], t[static_cast<std::size_t>(f[1])],
                                      t[static_cast<std::size_t>(f[2])]};
      std::array<std::int32_t, 3> key = tri;
      std::sort(key.begin(), key.end());
      auto [it, fresh] = seen.try_emplace(key, 0, tri);
      ++it->second.first;
    }
  std::vector<std::array<std::int32_t, 3>> out;
  for (const auto& [key, v] : seen)
    if (v.first == 1) out.push_back(v.second);
  return out;
}

}  // namespace keyhole::fem
