// Linear tetrahedra for small-strain elasticity: a mesh as plain arrays, structured
// meshes of a box and of a thick-walled tube (each hexahedron of the grid split into
// six tetrahedra about one diagonal, so neighbouring hexahedra share their faces'
// triangles), and one element's volume and stiffness. Pure Eigen, allocation-free per
// element. The continuum tissue builds on it (see docs/architecture.md).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/types.hpp"

namespace keyhole::fem {

using Mat12 = Eigen::Matrix<double, 12, 12>;

struct TetMesh {
  std::vector<Vec3> x;                            // m, node positions at rest
  std::vector<std::array<std::int32_t, 4>> tets;  // node indices, positive volume
  std::vector<std::int32_t> region;               // per tetrahedron
};

// An isotropic linear-elastic material: Young's modulus and Poisson's ratio (< 0.5).
struct Material {
  double E = 1.0;   // Pa
  double nu = 0.3;  // –
};

// The box [0, size] meshed n.x × n.y × n.z hexahedra (six tetrahedra each), region 0.
TetMesh box_mesh(const Vec3& size, const Eigen::Vector3i& n);

// A thick-walled tube about the z axis: radii r_in < r_out, the angle from 0 to `angle`
// (2π: closed round, the seam's nodes shared), z from 0 to length; n_r × n_theta × n_z
// hexahedra in (r, θ, z), six tetrahedra each, region 0.
TetMesh tube_mesh(double r_in, double r_out, double angle, double length, int n_r, int n_theta, int n_z);

// The same with the radii given (increasing, n_r + 1 of them).
TetMesh tube_mesh(const std::vector<double>& radii, double angle, double length, int n_theta, int n_z);

// A closed tube (a channel through tissue) meshed at element size h at its inner wall:
// ⌈2π r_in / h⌉ cells round (at least 8), ⌈length / h⌉ along, and radially cells as deep
// as they are wide (radii growing geometrically to r_out), so the mesh is fine where a
// tool touches and coarse where the tissue is held.
TetMesh channel_mesh(double r_in, double r_out, double length, double h);

// Six times the signed volume of the tetrahedron (a, b, c, d): positive when d lies on
// the side of the triangle (a, b, c) its right-hand normal points to.
double six_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// The constant-strain tetrahedron's 12×12 stiffness K_e = V Bᵀ D B (u ordered node by
// node, x y z), for its rest positions X (positive volume).
Mat12 tet_stiffness(const std::array<Vec3, 4>& X, const Material& m);

// The deformation gradient F = dx/dX of the element (rest X, now x).
Mat3 deformation_gradient(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x);

// The rotation R of F's polar decomposition F = R U (U symmetric positive definite),
// det F > 0: by Newton's iteration on the polar factor (fast); and by the SVD
// (F = P S Qᵀ, R = P Qᵀ, the reference it is tested against, which also turns a
// reflecting F's factor into a rotation: polar_rotation falls back on it there).
Mat3 polar_rotation(const Mat3& F);
Mat3 polar_rotation_svd(const Mat3& F);

// Corotational linear elasticity: the element's rotation R, the rotation of F's polar
// decomposition (det R = +1), takes the linear element to the current frame, so a
// rigid motion costs nothing while small strains stay Hooke's. The nodal forces on the
// element's nodes (12, node by node), f = -R K (Rᵀ x - X) with K = tet_stiffness(X).
Eigen::Matrix<double, 12, 1> corotational_forces(const std::array<Vec3, 4>& X, const Mat12& K,
                                                 const std::array<Vec3, 4>& x, Mat3* rotation = nullptr);

// Compressible neo-Hookean (Bonet & Wood's form): W = μ/2 (I₁ - 3) - μ ln J + λ/2 (ln J)²
// per unit rest volume, μ and λ the Lamé parameters of (E, ν), so that small strains
// are Hooke's. Its energy (J), the nodal forces -∂(V W)/∂x and their tangent ∂f/∂x
// as a stiffness, ∂(-f)/∂x (12 × 12), at the element's current positions; an inverted
// element (J <= 0) has infinite energy, no forces and no tangent (the caller refuses
// the state).
double neo_hookean_energy(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x, const Material& m);
Eigen::Matrix<double, 12, 1> neo_hookean_forces(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x,
                                                const Material& m);
Mat12 neo_hookean_tangent(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x, const Material& m);

}  // namespace keyhole::fem
