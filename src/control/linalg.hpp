// Small fixed-size linear algebra for the controllers: a 3x3 solve that never
// inverts a near-singular matrix blindly. Header-light, allocation-free.
#pragma once

#include <Eigen/Core>

namespace keyhole::control {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Below this Hadamard ratio a matrix is treated as singular: the solve switches to
// damped least squares and scene validation refuses it as a J_hat0.
inline constexpr double kSingularRatio = 1e-3;

// |det M| / (|r0| |r1| |r2|): 1 for orthogonal rows, 0 for singular, scale-free
// (Hadamard's inequality bounds it by 1). 0 for a matrix with a zero row.
double hadamard_ratio(const Mat3& m);

enum class SolveKind { exact, damped };

struct SolveResult {
  Vec3 x;
  SolveKind kind;
};

// x with M x = b. When M is near singular (hadamard_ratio < kSingularRatio) returns
// the damped least-squares solution M^T (M M^T + lambda^2 I)^-1 b instead, with
// lambda scaled to M, so the command stays bounded and points the right way.
SolveResult guarded_solve(const Mat3& m, const Vec3& b);

}  // namespace keyhole::control
