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

LinearSolution solve(const LinearProblem& p) {
  const TetMesh& mesh = *p.mesh;
  const int n = static_cast<int>(3 * mesh.x.size());
  // the free unknowns numbered in order; a prescribed one moves to the right-hand side
  std::vector<int> free(static_cast<std::size_t>(n), -1);
  int nf = 0;
  for (int d = 0; d < n; ++d)
    if (std::isnan(p.fixed[static_cast<std::size_t>(d)])) free[static_cast<std::size_t>(d)] = nf++;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(mesh.tets.size() * 144);
  Eigen::VectorXd rhs(nf);
  for (int d = 0; d < n; ++d)
    if (free[static_cast<std::size_t>(d)] >= 0) rhs[free[static_cast<std::size_t>(d)]] = p.force[static_cast<std::size_t>(d)];
  std::vector<double> full(static_cast<std::size_t>(n), 0.0);  // K u over every unknown, for the reactions
  std::vector<Mat12> ke(mesh.tets.size());
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const auto& t = mesh.tets[e];
    const std::array<Vec3, 4> X{mesh.x[t[0]], mesh.x[t[1]], mesh.x[t[2]], mesh.x[t[3]]};
    ke[e] = tet_stiffness(X, p.materials[static_cast<std::size_t>(mesh.region[e])]);
    for (int a = 0; a < 12; ++a) {
      const int ga = 3 * t[static_cast<std::size_t>(a / 3)] + a % 3, fa = free[static_cast<std::size_t>(ga)];
      if (fa < 0) continue;
      for (int b = 0; b < 12; ++b) {
        const int gb = 3 * t[static_cast<std::size_t>(b / 3)] + b % 3, fb = free[static_cast<std::size_t>(gb)];
        if (fb >= 0) entries.emplace_back(fa, fb, ke[e](a, b));
        else rhs[fa] -= ke[e](a, b) * p.fixed[static_cast<std::size_t>(gb)];
      }
    }
  }
  Eigen::SparseMatrix<double> K(nf, nf);
  K.setFromTriplets(entries.begin(), entries.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt(K);
  LinearSolution s;
  s.u.assign(mesh.x.size(), Vec3::Zero());
  s.reaction.assign(mesh.x.size(), Vec3::Zero());
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return s;
  const Eigen::VectorXd y = ldlt.solve(rhs);
  for (int d = 0; d < n; ++d) {
    const int f = free[static_cast<std::size_t>(d)];
    s.u[static_cast<std::size_t>(d / 3)][d % 3] = f >= 0 ? y[f] : p.fixed[static_cast<std::size_t>(d)];
  }
  // reactions: K u - f at the prescribed unknowns
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const auto& t = mesh.tets[e];
    Eigen::Matrix<double, 12, 1> ue;
    for (int a = 0; a < 4; ++a) ue.segment<3>(3 * a) = s.u[static_cast<std::size_t>(t[static_cast<std::size_t>(a)])];
    const Eigen::Matrix<double, 12, 1> fe = ke[e] * ue;
    for (int a = 0; a < 12; ++a) full[static_cast<std::size_t>(3 * t[static_cast<std::size_t>(a / 3)] + a % 3)] += fe[a];
  }
  for (int d = 0; d < n; ++d)
    if (free[static_cast<std::size_t>(d)] < 0)
      s.reaction[static_cast<std::size_t>(d / 3)][d % 3] = full[static_cast<std::size_t>(d)] - p.force[static_cast<std::size_t>(d)];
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
