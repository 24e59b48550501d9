// The linear-elastic static problem on a tetrahedral mesh: K u = f with some
// displacements prescribed, K assembled from the elements (fem/tet.hpp) into a sparse
// matrix and solved by a sparse LDLᵀ factorisation with a fill-reducing (AMD)
// ordering, Eigen's. The reference the continuum tissue is checked against.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "fem/tet.hpp"

namespace keyhole::fem {

struct LinearProblem {
  const TetMesh* mesh = nullptr;
  std::vector<Material> materials;  // per region
  // prescribed displacement per node and axis (NaN: free), 3 per node
  std::vector<double> fixed;
  std::vector<double> force;        // N, 3 per node
};

struct LinearSolution {
  std::vector<Vec3> u;         // m, per node
  std::vector<Vec3> reaction;  // N, at the prescribed displacements (zero elsewhere)
  bool ok = false;             // false: K on the free unknowns is singular
};

// A problem on `mesh`, every displacement free, no force, one material.
LinearProblem linear_problem(const TetMesh& mesh, const Material& m);
// Prescribes node i's displacement along `axis` (0, 1, 2).
void fix(LinearProblem& p, std::int32_t i, int axis, double value);

LinearSolution solve(const LinearProblem& p);

// The nodal forces of a uniform pressure p (Pa) on boundary triangles (a, b, c) of the
// solid, outward ((b - a) × (c - a) points out of it): the traction -p n, a third of
// each triangle's force to each corner, into `force` (3 per node).
void add_pressure(std::vector<double>& force, const std::vector<Vec3>& x,
                  const std::vector<std::array<std::int32_t, 3>>& triangles, double p);

// The mesh's boundary triangles (faces of one tetrahedron only), outward.
std::vector<std::array<std::int32_t, 3>> boundary(const TetMesh& mesh);

}  // namespace keyhole::fem
