// The linear-elastic static problem on a tetrahedral mesh: K u = f with some
// displacements prescribed, K assembled from the elements (fem/tet.hpp) into a sparse
// matrix and solved by a sparse LDLᵀ factorisation with a fill-reducing (AMD)
// ordering, Eigen's. The reference the continuum tissue is checked against.
#pragma once

#include <cstdint>
#include <memory>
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

// The large-deformation laws: corotational linear elasticity (Hooke's element turned
// with each element's rotation: rigid motions cost nothing, strains are small-strain
// Hooke's) and compressible neo-Hookean (fem/tet.hpp).
enum class Law : std::uint8_t { corotational, neo_hookean };

// The element's nodal forces and stiffness (the tangent of -f; for the corotational
// law R K Rᵀ, the rotation's own variation left out: symmetric, and exact at rest)
// under `law`: X the rest corners, K0 Hooke's stiffness there (the corotational law's;
// the neo-Hookean law ignores it). False when the element is inverted.
bool element_forces(Law law, const std::array<Vec3, 4>& X, const Mat12& K0, const std::array<Vec3, 4>& x,
                    const Material& m, Eigen::Matrix<double, 12, 1>& f);
Mat12 element_tangent(Law law, const std::array<Vec3, 4>& X, const Mat12& K0, const std::array<Vec3, 4>& x,
                      const Material& m);
double element_energy(Law law, const std::array<Vec3, 4>& X, const Mat12& K0, const std::array<Vec3, 4>& x,
                      const Material& m);

// Hooke's stiffness of every element of p's mesh at rest, with its region's material.
std::vector<Mat12> rest_stiffness(const LinearProblem& p);

// Static equilibrium under `law` from the rest (as solve_neo_hookean, which is this with
// the neo-Hookean law); `ke`: rest_stiffness(p) (the corotational law's). With `start`
// (positions near the answer: the last equilibrium of a slightly different problem),
// Newton starts there with the prescribed displacements applied at once, and `steps`
// is ignored.
LinearSolution solve_static(const LinearProblem& p, Law law, const std::vector<Mat12>& ke, int steps = 4,
                            double tolerance = 1e-10, const std::vector<Vec3>* start = nullptr);

// The stored energy of the mesh at x under `law`, J (inf: an element inverted).
double strain_energy(const LinearProblem& p, Law law, const std::vector<Mat12>& ke, const std::vector<Vec3>& x);

// The factor of the tangent stiffness at x under `law` on p's free unknowns (those p
// does not prescribe; the prescribed ones held): the tissue linearised about a
// preload, with `wall` the nodes a tool touches. Solves with it allocate nothing, so a
// step may take them.
class Tangent {
 public:
  Tangent(const LinearProblem& p, Law law, const std::vector<Mat12>& ke, const std::vector<Vec3>& x,
          const std::vector<std::int32_t>& wall);
  ~Tangent();
  Tangent(const Tangent&) = delete;
  Tangent& operator=(const Tangent&) = delete;
  bool ok() const;  // false: singular (or not positive definite)
  // the compliance of the wall (as wall_compliance, at this tangent)
  Eigen::MatrixXd compliance() const;
  // u = K⁻¹ f over every unknown (3 per node; the held ones 0). `work`: two vectors of
  // the free unknowns' size (scratch()'s), so the solve allocates nothing.
  void solve(const std::vector<double>& f, std::vector<double>& u, Eigen::VectorXd& work) const;
  Eigen::Index scratch() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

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
