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

// The same problem with a compressible neo-Hookean material (large deformations):
// static equilibrium by Newton's method on the tangent, the prescribed displacements
// and the forces applied in `steps` equal load steps, each step's Newton stopped when
// the free forces' residual falls below `tolerance` times the largest force seen
// (a step that would invert an element is halved). `ok` false: not converged.
LinearSolution solve_neo_hookean(const LinearProblem& p, int steps = 4, double tolerance = 1e-10);

// The compliance of a set of nodes (the wall a tool touches): C (3w × 3w, m/N), the
// displacements of those nodes under unit forces on them, the problem's prescribed
// displacements held at zero and its forces ignored: the condensation of the tissue
// onto its wall that a contact solve on the wall takes (orifice::Wall). One sparse
// factorisation, then one solve per wall coordinate. Empty when K is singular.
Eigen::MatrixXd wall_compliance(const LinearProblem& p, const std::vector<std::int32_t>& wall);

// The nodal forces of a uniform pressure p (Pa) on boundary triangles (a, b, c) of the
// solid, outward ((b - a) × (c - a) points out of it): the traction -p n, a third of
// each triangle's force to each corner, into `force` (3 per node).
void add_pressure(std::vector<double>& force, const std::vector<Vec3>& x,
                  const std::vector<std::array<std::int32_t, 3>>& triangles, double p);

// The mesh's boundary triangles (faces of one tetrahedron only), outward.
std::vector<std::array<std::int32_t, 3>> boundary(const TetMesh& mesh);

}  // namespace keyhole::fem
