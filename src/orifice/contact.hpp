// The shaft on a condensed wall: contact and Coulomb friction solved as constraints
// on the wall nodes of a tissue that is linear viscoelastic about a preloaded rest.
//
// A tissue kind (the spring network; a finite-element mesh would do the same) hands
// over the compliance of its wall, C (3w x 3w: the wall nodes' displacements under
// unit forces on them, of the tissue's instantaneous tangent at the preload), the
// preloaded wall positions and the forces that hold them there. Its relaxation is
// one Prony series for the whole tissue, E(t) = E0 (g_inf + sum_i g_i exp(-t / tau_i)),
// so the Maxwell arms' state lies in the span of the wall's forces too: the
// condensation is exact at every instant, not only at rest, and a step costs the
// wall's size, not the tissue's.
//
// Contact has no stiffness: a wall node that touches the shaft is bound to a point
// on the shaft's surface (it moves with the shaft) while its force stays inside the
// friction cone, |f_t| <= mu_s f_n (stuck) or mu_k f_n (sliding); a node whose force
// leaves the cone slides along the surface until its force is back on the kinetic
// cone; a node the shaft pulls on (f_n < 0) is let go; a free node the shaft reaches
// is bound where it lands. See docs/orifices.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/schema.hpp"
#include "core/types.hpp"

namespace keyhole::orifice {

struct Shaft;
struct Load;

// The tissue's relaxation function as a Prony series (weights of E0, times in s).
struct Relaxation {
  double g_inf = 1.0;          // E_inf / E0
  std::vector<double> g, tau;  // the Maxwell arms, sum g = 1 - g_inf
  int arms() const { return static_cast<int>(g.size()); }
};
inline constexpr int kMaxArms = 8;  // Maxwell arms a Prony series may have

// A tissue kind's series from its keys: `weights` and `times` where written (they
// replace the one arm), else one arm of 1 - long_term_ratio relaxing in creep_time
// (none at a ratio of 1).
Relaxation prony_series(double long_term_ratio, double creep_time, const std::vector<double>& weights,
                        const std::vector<double>& times);
// What a written series must satisfy: a time per weight, and some long-term stiffness
// left (its keys under `block`, "orifice.network").
void prony_check(const std::string& block, const std::vector<double>& weights, const std::vector<double>& times,
                 std::vector<KeyProblem>& out);

enum class Bond : std::uint8_t { open, stuck, sliding };

// One trial's condensed wall: what the tissue handed over at its last preload and
// what the steps have done since. Sized once (wall_begin); a step allocates nothing.
struct Wall {
  int w = 0;                  // wall nodes
  Eigen::MatrixXd C;          // m/N, 3w x 3w, the wall's instantaneous compliance
  Eigen::VectorXd xp;         // m, preloaded wall positions
  Eigen::VectorXd lam_p;      // N, the forces on the wall nodes at the preload
  Eigen::VectorXd C_lam_p;    // m, C lam_p
  Eigen::VectorXd lam;        // N, this step's forces of the shaft on the wall nodes
  Eigen::VectorXd u;          // m, wall displacement from the preload
  Eigen::MatrixXd Q;          // m, 3w x arms: the arms' state on the wall (u's units)
  // the whole tissue's displacement and arms are C_all y (C_all: every node's
  // displacement under unit wall forces): their images in wall-force space
  Eigen::VectorXd y_u;        // N
  Eigen::MatrixXd y_Q;        // N, 3w x arms
  std::vector<Bond> bond;     // per wall node
  std::vector<Vec3> stick;    // the bound point on the shaft, in the instrument's frame about W
  std::vector<std::uint8_t> slid;  // slid this step
  // the bound nodes (wall indices, in the order they were bound) and their stiffness
  // S = (C_BB / g_eff)^-1
  std::vector<int> bound;
  Eigen::MatrixXd S;          // N/m, top-left 3 |bound| used
  double S_geff = 0.0;
  bool factored = false;
  // scratch
  Eigen::VectorXd xf, rhs, lam_b, x;
  Eigen::MatrixXd work;       // the inverse's factor
  int since_factor = 0;       // bound-set updates since S was made from C
  std::vector<Vec3> P, P0, N; // by wall node: its point now and at the step's start, the normal there
  std::vector<Vec3> E;        // by slider: its force's direction
  std::vector<std::uint8_t> frozen;  // driven backwards: stuck for the rest of the step
  // bound or let go this step: a node changes its contact once a step (the set then
  // settles in a few passes; what is left, the next step resolves)
  std::vector<std::uint8_t> changed;
  Eigen::MatrixXd G, Z;       // 3w x 3, the bound-set updates' columns
  Eigen::MatrixXd SG;         // 3w x 6
  Mat6 K = Mat6::Zero();      // N/m, N, N m: the load's stiffness (Load::stiffness)
  int K_at = -1, K_age = 0;   // the set it was made for (since_factor then), steps since
  std::vector<int> D;         // the sliders (bound indices)
  std::vector<Eigen::Matrix<double, 3, 2>> T;
  std::vector<Eigen::Matrix<double, 2, 3>> Bc;
  Eigen::MatrixXd M;          // the sliders' system, 2w x 2w
  Eigen::VectorXd a;
  std::int64_t factorizations = 0, iterations = 0;
};

struct WallFriction {
  double mu_k = 0.0, mu_s = 0.0;
};

// Sizes the wall for w nodes (every field zero, every node open).
void wall_begin(Wall& s, int w, int arms);

// Takes a new preload: C, the wall positions and forces there; the arms rest, the
// bound nodes keep their bonds (stick points as given in s.stick).
void wall_preload(Wall& s, const Eigen::MatrixXd& C, const Eigen::VectorXd& xp, const Eigen::VectorXd& lam_p);

// The constraint solve for the shaft where it is, then the arms' step of dt: the
// forces on the wall nodes (s.lam), their positions (s.x) and the load on the shaft.
// `area`: each wall node's patch of wall, m^2 (the peak pressure).
Load wall_step(const Relaxation& rel, const WallFriction& fr, const std::vector<double>& area, Wall& s,
               const Shaft& sh, double dt);

// Stored energy of the wall's tissue relative to its preload, J: the preload's work
// lam_p . u, the long-term spring's and every arm's.
double wall_energy(const Relaxation& rel, const Wall& s);

// The shaft's surface: the point of the axis segment [W, T] nearest to p, false behind
// W (s < 0). With it, the outward normal and the distance from the axis.
bool shaft_nearest(const Shaft& sh, const Vec3& p, Vec3& at, Vec3& n, double& dist);

// The inverse of the symmetric positive definite n x n matrix in the top-left corner
// of M (column-major, leading dimension ld, both triangles), in place, by its Cholesky
// factor (in T, same shape); false (M then undefined) when it is not positive
// definite. No allocation.
bool spd_invert(double* M, double* T, int n, int ld);

// Solves the n x n system in the top-left corner of A (column-major, leading
// dimension ld; destroyed) for b in place, by Gaussian elimination with partial
// pivoting; false when singular. No allocation.
bool lu_solve(double* A, double* b, int n, int ld);

}  // namespace keyhole::orifice
