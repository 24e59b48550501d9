#include "fem/tet.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/LU>
#include <Eigen/SVD>

namespace keyhole::fem {

namespace {

// The six tetrahedra of a hexahedron whose corners c[i] are numbered by their bits
// (i = x + 2 y + 4 z), all about the diagonal 0-7: each is the corner path 0 -> a -> b
// -> 7 along the edges, one per order of the three axes (the Kuhn split). Every face
// of the grid is cut by the diagonal from its lowest to its highest corner, so
// neighbouring hexahedra agree on their shared faces.
constexpr int kKuhn[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

void split(TetMesh& m, const std::array<std::int32_t, 8>& c) {
  for (const auto& t : kKuhn) {
    std::array<std::int32_t, 4> e{c[t[0]], c[t[1]], c[t[2]], c[t[3]]};
    // half of the six are left-handed in the grid's axes: turn them
    if (six_volume(m.x[e[0]], m.x[e[1]], m.x[e[2]], m.x[e[3]]) < 0.0) std::swap(e[2], e[3]);
    m.tets.push_back(e);
    m.region.push_back(0);
  }
}

}  // namespace

double six_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return (b - a).cross(c - a).dot(d - a);
}

TetMesh box_mesh(const Vec3& size, const Eigen::Vector3i& n) {
  TetMesh m;
  const auto at = [&](int i, int j, int k) { return (k * (n.y() + 1) + j) * (n.x() + 1) + i; };
  for (int k = 0; k <= n.z(); ++k)
    for (int j = 0; j <= n.y(); ++j)
      for (int i = 0; i <= n.x(); ++i)
        m.x.emplace_back(size.x() * i / n.x(), size.y() * j / n.y(), size.z() * k / n.z());
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        std::array<std::int32_t, 8> c;
        for (int b = 0; b < 8; ++b) c[static_cast<std::size_t>(b)] = at(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
        split(m, c);
      }
  return m;
}

TetMesh tube_mesh(const std::vector<double>& radii, double angle, double length, int n_theta, int n_z) {
  TetMesh m;
  const int n_r = static_cast<int>(radii.size()) - 1;
  const bool closed = std::abs(angle - 2.0 * 3.141592653589793) < 1e-12;
  const int n_t = closed ? n_theta : n_theta + 1;  // distinct angles
  const auto at = [&](int i, int j, int k) { return (k * n_t + (closed ? j % n_theta : j)) * (n_r + 1) + i; };
  for (int k = 0; k <= n_z; ++k)
    for (int j = 0; j < n_t; ++j)
      for (int i = 0; i <= n_r; ++i) {
        const double r = radii[static_cast<std::size_t>(i)], th = angle * j / n_theta;
        m.x.emplace_back(r * std::cos(th), r * std::sin(th), length * k / n_z);
      }
  for (int k = 0; k < n_z; ++k)
    for (int j = 0; j < n_theta; ++j)
      for (int i = 0; i < n_r; ++i) {
        std::array<std::int32_t, 8> c;
        for (int b = 0; b < 8; ++b) c[static_cast<std::size_t>(b)] = at(i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
        split(m, c);
      }
  return m;
}

TetMesh tube_mesh(double r_in, double r_out, double angle, double length, int n_r, int n_theta, int n_z) {
  std::vector<double> radii;
  for (int i = 0; i <= n_r; ++i) radii.push_back(r_in + (r_out - r_in) * i / n_r);
  return tube_mesh(radii, angle, length, n_theta, n_z);
}

TetMesh channel_mesh(double r_in, double r_out, double length, double h) {
  const int n_theta = std::max(8, static_cast<int>(std::ceil(2.0 * 3.141592653589793 * r_in / h - 1e-9)));
  const double dtheta = 2.0 * 3.141592653589793 / n_theta;
  // cells as deep as they are wide: the radii grow geometrically by (1 + dθ)
  const int n_r = std::max(1, static_cast<int>(std::ceil(std::log(r_out / r_in) / std::log1p(dtheta) - 1e-9)));
  std::vector<double> radii;
  for (int i = 0; i <= n_r; ++i) radii.push_back(r_in * std::pow(r_out / r_in, static_cast<double>(i) / n_r));
  radii.back() = r_out;
  const int n_z = std::max(1, static_cast<int>(std::ceil(length / h - 1e-9)));
  return tube_mesh(radii, 2.0 * 3.141592653589793, length, n_theta, n_z);
}

Mat12 tet_stiffness(const std::array<Vec3, 4>& X, const Material& mat) {
  // shape-function gradients: [1 x]ᵀ of the corners inverted
  Eigen::Matrix4d P;
  for (int a = 0; a < 4; ++a) P.row(a) << 1.0, X[static_cast<std::size_t>(a)].transpose();
  const Eigen::Matrix4d C = P.inverse();  // column a: the coefficients of N_a
  const double V = std::abs(P.determinant()) / 6.0;
  // B (6 × 12): strains (xx, yy, zz, 2yz, 2xz, 2xy) from the nodal displacements
  Eigen::Matrix<double, 6, 12> B = Eigen::Matrix<double, 6, 12>::Zero();
  for (int a = 0; a < 4; ++a) {
    const double gx = C(1, a), gy = C(2, a), gz = C(3, a);
    const int c = 3 * a;
    B(0, c) = gx;
    B(1, c + 1) = gy;
    B(2, c + 2) = gz;
    B(3, c + 1) = gz, B(3, c + 2) = gy;
    B(4, c) = gz, B(4, c + 2) = gx;
    B(5, c) = gy, B(5, c + 1) = gx;
  }
  // isotropic D from the Lamé parameters
  const double lambda = mat.E * mat.nu / ((1.0 + mat.nu) * (1.0 - 2.0 * mat.nu));
  const double mu = mat.E / (2.0 * (1.0 + mat.nu));
  Eigen::Matrix<double, 6, 6> D = Eigen::Matrix<double, 6, 6>::Zero();
  D.topLeftCorner<3, 3>().setConstant(lambda);
  D.topLeftCorner<3, 3>().diagonal().array() += 2.0 * mu;
  D.bottomRightCorner<3, 3>().diagonal().setConstant(mu);
  return V * B.transpose() * D * B;
}

namespace {

// the rest shape's matrix Dm (edges from node 0 as columns), its inverse, and the
// rest volume
struct Rest {
  Mat3 Dm_inv;
  double V;
};
Rest rest_of(const std::array<Vec3, 4>& X) {
  Mat3 Dm;
  for (int c = 0; c < 3; ++c) Dm.col(c) = X[static_cast<std::size_t>(c + 1)] - X[0];
  return {Dm.inverse(), std::abs(Dm.determinant()) / 6.0};
}

// the gradients of the shape functions in the rest frame, as the rows of G (4 × 3):
// row a is grad N_a (row 0 = -(sum of the others))
Eigen::Matrix<double, 4, 3> shape_gradients(const Mat3& Dm_inv) {
  Eigen::Matrix<double, 4, 3> G;
  G.bottomRows<3>() = Dm_inv;
  G.row(0) = -Dm_inv.colwise().sum();
  return G;
}

Mat3 current_edges(const std::array<Vec3, 4>& x) {
  Mat3 Ds;
  for (int c = 0; c < 3; ++c) Ds.col(c) = x[static_cast<std::size_t>(c + 1)] - x[0];
  return Ds;
}

void lame(const Material& m, double& mu, double& lambda) {
  mu = m.E / (2.0 * (1.0 + m.nu));
  lambda = m.E * m.nu / ((1.0 + m.nu) * (1.0 - 2.0 * m.nu));
}

}  // namespace

Mat3 deformation_gradient(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x) {
  return current_edges(x) * rest_of(X).Dm_inv;
}

Mat3 polar_rotation_svd(const Mat3& F) {
  const Eigen::JacobiSVD<Mat3> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);  // a rotation, not a reflection
  return U * V.transpose();
}

Mat3 polar_rotation(const Mat3& F) {
  // Higham's Newton iteration on the polar factor, X <- (g X + X^-T / g) / 2, scaled by
  // g = (|X^-1| / |X|)^(1/2) (Frobenius) while far from converged: quadratic, a handful
  // of 3 x 3 inverses for any strain a tissue takes, where a Jacobi SVD costs several
  // times more. X^-T is the cofactor matrix over the determinant.
  double det = F.determinant();
  if (!(det > 0.0)) return polar_rotation_svd(F);  // a reflection (an inverted element): the SVD's
  Mat3 X = F;
  for (int it = 0; it < 30; ++it) {
    Mat3 cof;
    cof.col(0) = X.col(1).cross(X.col(2));
    cof.col(1) = X.col(2).cross(X.col(0));
    cof.col(2) = X.col(0).cross(X.col(1));
    const Mat3 inv_t = cof / det;  // X^-T
    const double nx = X.squaredNorm(), ni = inv_t.squaredNorm();
    const double g = it < 6 ? std::sqrt(std::sqrt(ni / nx)) : 1.0;
    const Mat3 next = 0.5 * (g * X + inv_t / g);
    const double change = (next - X).squaredNorm();
    X = next;
    // quadratic: a step of 1e-12 leaves an error of ~1e-24 (|X| = sqrt(3) at a rotation)
    if (change < 1e-24) break;
    det = X.determinant();
  }
  return X;
}

Eigen::Matrix<double, 12, 1> corotational_forces(const std::array<Vec3, 4>& X, const Mat12& K,
                                                 const std::array<Vec3, 4>& x, Mat3* rotation) {
  const Mat3 R = polar_rotation(deformation_gradient(X, x));
  if (rotation) *rotation = R;
  Eigen::Matrix<double, 12, 1> d;  // R^T x - X, node by node
  for (int a = 0; a < 4; ++a)
    d.segment<3>(3 * a) = R.transpose() * x[static_cast<std::size_t>(a)] - X[static_cast<std::size_t>(a)];
  const Eigen::Matrix<double, 12, 1> local = K * d;
  Eigen::Matrix<double, 12, 1> f;
  for (int a = 0; a < 4; ++a) f.segment<3>(3 * a) = -R * local.segment<3>(3 * a);
  return f;
}

double neo_hookean_energy(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x, const Material& m) {
  const Rest r = rest_of(X);
  const Mat3 F = current_edges(x) * r.Dm_inv;
  const double J = F.determinant();
  if (!(J > 0.0)) return std::numeric_limits<double>::infinity();
  double mu, lambda;
  lame(m, mu, lambda);
  const double lnJ = std::log(J);
  return r.V * (0.5 * mu * ((F.transpose() * F).trace() - 3.0) - mu * lnJ + 0.5 * lambda * lnJ * lnJ);
}

Eigen::Matrix<double, 12, 1> neo_hookean_forces(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x,
                                                const Material& m) {
  const Rest r = rest_of(X);
  const Mat3 F = current_edges(x) * r.Dm_inv;
  const double J = F.determinant();
  Eigen::Matrix<double, 12, 1> f = Eigen::Matrix<double, 12, 1>::Zero();
  if (!(J > 0.0)) return f;
  double mu, lambda;
  lame(m, mu, lambda);
  const Mat3 Finv_T = F.inverse().transpose();
  const Mat3 P = mu * (F - Finv_T) + lambda * std::log(J) * Finv_T;  // first Piola-Kirchhoff
  const Eigen::Matrix<double, 4, 3> G = shape_gradients(r.Dm_inv);
  for (int a = 0; a < 4; ++a) f.segment<3>(3 * a) = -r.V * P * G.row(a).transpose();
  return f;
}

Mat12 neo_hookean_tangent(const std::array<Vec3, 4>& X, const std::array<Vec3, 4>& x, const Material& m) {
  const Rest r = rest_of(X);
  const Mat3 F = current_edges(x) * r.Dm_inv;
  const double J = F.determinant();
  Mat12 K = Mat12::Zero();
  if (!(J > 0.0)) return K;
  double mu, lambda;
  lame(m, mu, lambda);
  const Mat3 Fi = F.inverse();  // Fi(J, i) = F^-1_Ji
  const double c = mu - lambda * std::log(J);
  const Eigen::Matrix<double, 4, 3> G = shape_gradients(r.Dm_inv);
  // dP_iJ / dF_kL = mu d_ik d_JL + c Fi_Li Fi_Jk + lambda Fi_Ji Fi_Lk; the stiffness
  // K(a i, b k) = V sum_JL G_aJ (dP_iJ / dF_kL) G_bL (the tangent of -f)
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) {
      const Vec3 ga = G.row(a).transpose(), gb = G.row(b).transpose();
      const double gab = ga.dot(gb);
      // sum_JL G_aJ Fi_Li Fi_Jk G_bL = (Fi^T g_b)_i (Fi^T g_a)_k
      // sum_JL G_aJ Fi_Ji Fi_Lk G_bL = (Fi^T g_a)_i (Fi^T g_b)_k
      const Vec3 ha = Fi.transpose() * ga, hb = Fi.transpose() * gb;
      const Mat3 blk = mu * gab * Mat3::Identity() + c * hb * ha.transpose() + lambda * ha * hb.transpose();
      K.block<3, 3>(3 * a, 3 * b) = r.V * blk;
    }
  return K;
}

}  // namespace keyhole::fem
