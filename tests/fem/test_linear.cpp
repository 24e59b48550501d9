// Linear tetrahedral elasticity against the exact solutions of elasticity: the patch
// test, Lamé's thick-walled cylinder (its error falling as h^2 in L2), a cantilever
// against beam theory; and what an
// element must be (symmetric, its rigid motions free of force).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "fem/linear.hpp"

namespace keyhole::fem {
namespace {

TEST(Tet, StiffnessIsSymmetricAndRigidMotionsCostNothing) {
  const std::array<Vec3, 4> X{Vec3(0, 0, 0), Vec3(0.011, 0.001, -0.002), Vec3(0.002, 0.009, 0.001),
                              Vec3(-0.001, 0.002, 0.012)};
  ASSERT_GT(six_volume(X[0], X[1], X[2], X[3]), 0.0);
  const Mat12 K = tet_stiffness(X, {3e4, 0.45});
  EXPECT_LT((K - K.transpose()).norm(), 1e-12 * K.norm());
  // a translation and a small rotation (linearised: w × x) move no node against another
  const Vec3 t(1e-3, -2e-3, 5e-4), w(0.3, -0.1, 0.2);
  Eigen::Matrix<double, 12, 1> ut, ur;
  for (int a = 0; a < 4; ++a) {
    ut.segment<3>(3 * a) = t;
    ur.segment<3>(3 * a) = w.cross(X[static_cast<std::size_t>(a)]);
  }
  EXPECT_LT((K * ut).norm(), 1e-12 * K.norm() * ut.norm());
  EXPECT_LT((K * ur).norm(), 1e-12 * K.norm() * ur.norm());
  // six zero eigenvalues (the rigid motions), six positive (the strains)
  const Eigen::SelfAdjointEigenSolver<Mat12> es(K);
  const double top = es.eigenvalues().maxCoeff();
  int zero = 0, positive = 0;
  for (int i = 0; i < 12; ++i) (std::abs(es.eigenvalues()[i]) < 1e-10 * top ? zero : positive) += 1;
  EXPECT_EQ(zero, 6);
  EXPECT_EQ(positive, 6);
}

// a deformed element: a stretch and shear of a few per cent, then a rotation of 50°
std::array<Vec3, 4> deformed(const std::array<Vec3, 4>& X, const Mat3& R, double strain) {
  Mat3 F = Mat3::Identity();
  F(0, 0) += strain, F(1, 1) -= 0.5 * strain, F(0, 2) += 0.7 * strain, F(2, 1) += 0.3 * strain;
  std::array<Vec3, 4> x;
  for (int a = 0; a < 4; ++a) x[a] = R * F * X[a] + Vec3(1e-3, -2e-3, 4e-3);
  return x;
}

const std::array<Vec3, 4> kRestTet{Vec3(0, 0, 0), Vec3(0.011, 0.001, -0.002), Vec3(0.002, 0.009, 0.001),
                                   Vec3(-0.001, 0.002, 0.012)};

TEST(Tet, PolarRotationByNewtonIsTheSvds) {
  // F = R0 U over random rotations and stretches 0.3 ... 3 (far beyond a tissue's),
  // and reflecting F (an inverted element): the fast iteration's rotation is the SVD's
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), stretch(std::log(0.3), std::log(3.0));
  double worst = 0.0, worst_orth = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const Mat3 R0 = Eigen::AngleAxisd(3.0 * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    const Mat3 Q = Eigen::AngleAxisd(3.0 * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    const Vec3 s(std::exp(stretch(rng)), std::exp(stretch(rng)), std::exp(stretch(rng)));
    Mat3 F = R0 * Q * s.asDiagonal() * Q.transpose();
    if (k % 10 == 0) F.col(0) = -F.col(0);  // reflecting
    const Mat3 R = polar_rotation(F), ref = polar_rotation_svd(F);
    worst = std::max(worst, (R - ref).cwiseAbs().maxCoeff());
    worst_orth = std::max(worst_orth, (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff());
    EXPECT_GT(R.determinant(), 0.0);
    if (k % 10 != 0) {
      EXPECT_LT((R - R0).cwiseAbs().maxCoeff(), 1e-10);  // F = R0 (Q S Q^T): R0 is its rotation
    }
  }
  std::printf("polar rotation, Newton against SVD: largest difference %.2e, orthogonality %.2e\n", worst,
              worst_orth);
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(worst_orth, 1e-13);
}

TEST(Tet, RigidRotationsCostNothingForTheNonlinearMaterials) {
  // 50° about a skew axis: the linear element resists it, the corotational and the
  // neo-Hookean ones do not
  const Mat3 R = Eigen::AngleAxisd(0.87, Vec3(1, 2, -1).normalized()).toRotationMatrix();
  const Material mat{3e4, 0.45};
  const Mat12 K = tet_stiffness(kRestTet, mat);
  const std::array<Vec3, 4> x = deformed(kRestTet, R, 0.0);
  Eigen::Matrix<double, 12, 1> u;
  for (int a = 0; a < 4; ++a) u.segment<3>(3 * a) = x[a] - kRestTet[a];
  const double scale = (K * u).norm();
  EXPECT_GT(scale, 1e-3);  // Hooke's element pushes back on a rotation
  Mat3 Rc;
  EXPECT_LT(corotational_forces(kRestTet, K, x, &Rc).norm(), 1e-12 * scale);
  EXPECT_LT((Rc - R).norm(), 1e-12);
  EXPECT_LT(neo_hookean_forces(kRestTet, x, mat).norm(), 1e-12 * scale);
  EXPECT_NEAR(neo_hookean_energy(kRestTet, x, mat), 0.0, 1e-18);
}

TEST(Tet, SmallStrainsAreHookesForEveryMaterial) {
  const Material mat{3e4, 0.3};
  const Mat12 K = tet_stiffness(kRestTet, mat);
  // at rest the neo-Hookean tangent is Hooke's stiffness
  EXPECT_LT((neo_hookean_tangent(kRestTet, kRestTet, mat) - K).norm(), 1e-10 * K.norm());
  // a 1e-6 strain: the forces are Hooke's to second order
  for (double strain : {1e-4, 1e-6}) {
    const std::array<Vec3, 4> x = deformed(kRestTet, Mat3::Identity(), strain);
    Eigen::Matrix<double, 12, 1> u;
    for (int a = 0; a < 4; ++a) u.segment<3>(3 * a) = x[a] - kRestTet[a];
    const Eigen::Matrix<double, 12, 1> hooke = -K * u;
    EXPECT_LT((corotational_forces(kRestTet, K, x) - hooke).norm(), 10 * strain * hooke.norm()) << strain;
    EXPECT_LT((neo_hookean_forces(kRestTet, x, mat) - hooke).norm(), 10 * strain * hooke.norm()) << strain;
  }
}

TEST(Tet, NeoHookeanForcesAreTheEnergysGradientAndTheTangentTheirs) {
  // central differences at a large, rotated deformation (20 % strain)
  const Mat3 R = Eigen::AngleAxisd(0.4, Vec3(0, 1, 1).normalized()).toRotationMatrix();
  const Material mat{3e4, 0.45};
  const std::array<Vec3, 4> x = deformed(kRestTet, R, 0.2);
  const Eigen::Matrix<double, 12, 1> f = neo_hookean_forces(kRestTet, x, mat);
  const Mat12 Kt = neo_hookean_tangent(kRestTet, x, mat);
  const double h = 1e-7;
  Eigen::Matrix<double, 12, 1> grad;
  Mat12 dfdx;
  for (int j = 0; j < 12; ++j) {
    std::array<Vec3, 4> p = x, q = x;
    p[j / 3][j % 3] += h;
    q[j / 3][j % 3] -= h;
    grad[j] = (neo_hookean_energy(kRestTet, p, mat) - neo_hookean_energy(kRestTet, q, mat)) / (2 * h);
    dfdx.col(j) = (neo_hookean_forces(kRestTet, p, mat) - neo_hookean_forces(kRestTet, q, mat)) / (2 * h);
  }
  EXPECT_LT((f + grad).norm(), 1e-6 * f.norm());
  EXPECT_LT((Kt + dfdx).norm(), 1e-6 * Kt.norm());
  EXPECT_LT((Kt - Kt.transpose()).norm(), 1e-10 * Kt.norm());  // a potential's: symmetric
  // an inverted element is refused: no forces, infinite energy
  std::array<Vec3, 4> flat = kRestTet;
  flat[3] = Vec3(0.003, 0.003, -0.004);
  EXPECT_TRUE(std::isinf(neo_hookean_energy(kRestTet, flat, mat)));
  EXPECT_EQ(neo_hookean_forces(kRestTet, flat, mat).norm(), 0.0);
}

TEST(Mesh, BoxAndTubeTetrahedraArePositiveAndFillTheirVolume) {
  const TetMesh box = box_mesh(Vec3(0.02, 0.01, 0.03), Eigen::Vector3i(3, 2, 4));
  EXPECT_EQ(box.tets.size(), 6u * 3 * 2 * 4);
  double v = 0.0;
  for (const auto& t : box.tets) {
    const double s = six_volume(box.x[t[0]], box.x[t[1]], box.x[t[2]], box.x[t[3]]);
    EXPECT_GT(s, 0.0);
    v += s / 6.0;
  }
  EXPECT_NEAR(v, 0.02 * 0.01 * 0.03, 1e-15);
  // a conforming mesh: its boundary is the box's six faces, 2 triangles per grid square
  EXPECT_EQ(boundary(box).size(), 2u * 2 * (3 * 2 + 2 * 4 + 3 * 4));
  // the closed tube shares its seam: its boundary is the inner and outer walls and the
  // two ends only
  const TetMesh tube = tube_mesh(0.01, 0.02, 2 * std::numbers::pi, 0.05, 2, 24, 5);
  EXPECT_EQ(tube.x.size(), 3u * 24 * 6);
  EXPECT_EQ(boundary(tube).size(), 2u * (2 * 24 * 5 + 2 * 2 * 24));
  double vt = 0.0;
  for (const auto& t : tube.tets) vt += six_volume(tube.x[t[0]], tube.x[t[1]], tube.x[t[2]], tube.x[t[3]]) / 6.0;
  // the polygonal annulus's area (24 sides) times the length
  const double poly = 0.5 * 24 * std::sin(2 * std::numbers::pi / 24) * (0.02 * 0.02 - 0.01 * 0.01);
  EXPECT_NEAR(vt, poly * 0.05, 1e-12 * vt);
}

TEST(Linear, PatchTestReproducesALinearFieldExactly) {
  // an irregular mesh (the interior nodes moved by up to 30 % of a cell), the boundary
  // given u = A x + c: every interior node must take the same linear field, since a
  // constant-strain element represents it exactly
  TetMesh m = box_mesh(Vec3(0.03, 0.02, 0.025), Eigen::Vector3i(5, 4, 5));
  const auto on_boundary = [](const Vec3& x) {
    return x.x() < 1e-12 || x.y() < 1e-12 || x.z() < 1e-12 || x.x() > 0.03 - 1e-12 || x.y() > 0.02 - 1e-12 ||
           x.z() > 0.025 - 1e-12;
  };
  std::uint64_t h = 12345;
  const auto jitter = [&] {
    h = h * 6364136223846793005ULL + 1442695040888963407ULL;
    return (static_cast<double>(h >> 11) * 0x1.0p-53 - 0.5) * 0.6;
  };
  for (Vec3& x : m.x)
    if (!on_boundary(x)) x += Vec3(0.006 * jitter(), 0.005 * jitter(), 0.005 * jitter());
  for (const auto& t : m.tets) ASSERT_GT(six_volume(m.x[t[0]], m.x[t[1]], m.x[t[2]], m.x[t[3]]), 0.0);
  Eigen::Matrix3d A;
  A << 1e-3, 2e-4, -3e-4, 5e-4, -8e-4, 1e-4, -2e-4, 3e-4, 6e-4;
  const Vec3 c(1e-5, -2e-5, 3e-5);
  LinearProblem p = linear_problem(m, {3e4, 0.4});
  int interior = 0;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    if (!on_boundary(m.x[i])) {
      ++interior;
      continue;
    }
    const Vec3 u = A * m.x[i] + c;
    for (int a = 0; a < 3; ++a) fix(p, static_cast<std::int32_t>(i), a, u[a]);
  }
  ASSERT_EQ(interior, 4 * 3 * 4);
  const LinearSolution s = solve(p);
  ASSERT_TRUE(s.ok);
  double worst = 0.0;
  for (std::size_t i = 0; i < m.x.size(); ++i) worst = std::max(worst, (s.u[i] - (A * m.x[i] + c)).norm());
  EXPECT_LT(worst, 1e-10 * (A * Vec3(0.03, 0.02, 0.025)).norm());
}

TEST(Linear, WallComplianceIsTheCondensedTissue) {
  // the foam's channel in miniature (a tube held at its outer radius): the wall's
  // compliance times a force on the wall is what the whole tissue's solve gives there
  const TetMesh m = tube_mesh(0.009, 0.02, 2 * std::numbers::pi, 0.01, 3, 16, 3);
  LinearProblem p = linear_problem(m, {3e4, 0.45});
  std::vector<std::int32_t> wall;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const double r = m.x[i].head<2>().norm();
    if (std::abs(r - 0.02) < 1e-12)
      for (int a = 0; a < 3; ++a) fix(p, static_cast<std::int32_t>(i), a, 0.0);
    if (std::abs(r - 0.009) < 1e-12) wall.push_back(static_cast<std::int32_t>(i));
  }
  ASSERT_EQ(wall.size(), 16u * 4);
  const Eigen::MatrixXd C = wall_compliance(p, wall);
  ASSERT_EQ(C.rows(), 3 * 64);
  EXPECT_LT((C - C.transpose()).norm(), 1e-10 * C.norm());  // Maxwell-Betti
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(C).eigenvalues().minCoeff(), 0.0);
  // a push on a few wall nodes
  Eigen::VectorXd f = Eigen::VectorXd::Zero(3 * 64);
  f.segment<3>(3 * 5) = Vec3(0.01, -0.002, 0.003);
  f.segment<3>(3 * 20) = Vec3(-0.004, 0.006, 0.0);
  f.segment<3>(3 * 41) = Vec3(0.0, 0.0, -0.005);
  for (std::size_t k = 0; k < wall.size(); ++k)
    for (int a = 0; a < 3; ++a) p.force[3 * static_cast<std::size_t>(wall[k]) + static_cast<std::size_t>(a)] = f[3 * static_cast<Eigen::Index>(k) + a];
  const LinearSolution s = solve(p);
  ASSERT_TRUE(s.ok);
  const Eigen::VectorXd u = C * f;
  double worst = 0.0;
  for (std::size_t k = 0; k < wall.size(); ++k)
    worst = std::max(worst, (s.u[static_cast<std::size_t>(wall[k])] - Vec3(u.segment<3>(3 * static_cast<Eigen::Index>(k)))).norm());
  EXPECT_LT(worst, 1e-10 * u.norm());
}

TEST(NeoHookean, AUniaxialStretchIsTheMaterialsLaw) {
  // a cube stretched 40 % along x between rollers (u_x = 0 at x = 0, the x = L face
  // moved), symmetric about y = 0 and z = 0, its other faces free: the state is the
  // homogeneous F = diag(s, t, t) with the lateral stress zero,
  //   mu (t - 1/t) + lambda ln(s t^2) / t = 0,
  // and the end carries P11 A0 = (mu (s - 1/s) + lambda ln(s t^2) / s) L^2
  const double L = 0.01, s = 1.4;
  const Material mat{3e4, 0.4};
  const double mu = mat.E / (2 * (1 + mat.nu)), lambda = mat.E * mat.nu / ((1 + mat.nu) * (1 - 2 * mat.nu));
  double t = 1.0;
  for (int i = 0; i < 50; ++i) {
    const double g = mu * (t - 1 / t) + lambda * std::log(s * t * t) / t;
    const double dg = mu * (1 + 1 / (t * t)) + lambda * (2 - std::log(s * t * t)) / (t * t);
    t -= g / dg;
  }
  const TetMesh m = box_mesh(Vec3(L, L, L), Eigen::Vector3i(3, 3, 3));
  LinearProblem p = linear_problem(m, mat);
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const auto k = static_cast<std::int32_t>(i);
    if (m.x[i].x() < 1e-12) fix(p, k, 0, 0.0);
    if (m.x[i].x() > L - 1e-12) fix(p, k, 0, (s - 1) * L);
    if (m.x[i].y() < 1e-12) fix(p, k, 1, 0.0);
    if (m.x[i].z() < 1e-12) fix(p, k, 2, 0.0);
  }
  const LinearSolution r = solve_neo_hookean(p, 4);
  ASSERT_TRUE(r.ok);
  double end = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    if (m.x[i].x() > L - 1e-12) end += r.reaction[i].x();
    const Vec3 want(s * m.x[i].x(), t * m.x[i].y(), t * m.x[i].z());
    worst = std::max(worst, (m.x[i] + r.u[i] - want).norm());
  }
  const double P11 = mu * (s - 1 / s) + lambda * std::log(s * t * t) / s;
  std::printf("uniaxial 40 %%: lateral stretch %.6f, end force %.6g N (law %.6g N)\n", t, end, P11 * L * L);
  EXPECT_LT(worst, 1e-9 * L);
  EXPECT_NEAR(end, P11 * L * L, 1e-8 * P11 * L * L);
  // large: Hooke's law would give E (s - 1) L^2, and a lateral stretch of 1 - nu (s - 1)
  EXPECT_GT(std::abs(end / (mat.E * (s - 1) * L * L) - 1), 0.05);
}

TEST(NeoHookean, PatchTestAtLargeStrainReproducesAHomogeneousDeformation) {
  // the jittered mesh's boundary given x = F X with 30 % stretch and shear: every
  // interior node must land on F X (a homogeneous state balances itself)
  TetMesh m = box_mesh(Vec3(0.02, 0.02, 0.02), Eigen::Vector3i(4, 4, 4));
  std::uint64_t h = 99;
  const auto jitter = [&] {
    h = h * 6364136223846793005ULL + 1442695040888963407ULL;
    return (static_cast<double>(h >> 11) * 0x1.0p-53 - 0.5) * 0.5;
  };
  const auto inside = [](const Vec3& x) { return (x.array() > 1e-12).all() && (x.array() < 0.02 - 1e-12).all(); };
  for (Vec3& x : m.x)
    if (inside(x)) x += 0.005 * Vec3(jitter(), jitter(), jitter());
  Mat3 F;
  F << 1.3, 0.2, 0.0, -0.1, 0.9, 0.15, 0.05, 0.0, 1.1;
  LinearProblem p = linear_problem(m, {3e4, 0.45});
  for (std::size_t i = 0; i < m.x.size(); ++i)
    if (!inside(m.x[i]))
      for (int a = 0; a < 3; ++a) fix(p, static_cast<std::int32_t>(i), a, ((F - Mat3::Identity()) * m.x[i])[a]);
  const LinearSolution r = solve_neo_hookean(p, 3);
  ASSERT_TRUE(r.ok);
  double worst = 0.0;
  for (std::size_t i = 0; i < m.x.size(); ++i) worst = std::max(worst, (m.x[i] + r.u[i] - F * m.x[i]).norm());
  EXPECT_LT(worst, 1e-9 * 0.02);
}

// the radial displacement of a thick-walled cylinder (radii a < b) under internal
// pressure p in plane strain (Lamé)
double lame_ur(double r, double a, double b, double p, const Material& m) {
  return (1.0 + m.nu) * p * a * a / (m.E * (b * b - a * a)) * ((1.0 - 2.0 * m.nu) * r + b * b / r);
}

// The errors of the displacement against Lamé's on a quarter of the cylinder (plane
// strain: u_z = 0 on both ends; symmetric about x = 0 and y = 0), n_r x n_theta cells:
// the largest error of u_r at the nodes and the field's L2 error over the mesh, each
// relative to its measure of the exact field (u_r at the bore, the exact field's L2 norm).
struct LameErrors {
  double nodal = 1.0, l2 = 1.0;
};

// The same cylinder of two bonded layers, a < r < c of `inner` and c < r < b of
// `outer`, in plane strain: in each layer u_r = A r + B / r, so
// sigma_r = 2 (lambda + mu) A - 2 mu B / r^2; sigma_r(a) = -p, sigma_r(b) = 0, and
// u_r and sigma_r continuous at c fix the four constants.
struct TwoLayers {
  double c;
  Material inner, outer;
};
double two_layer_ur(double r, double a, double b, double p, const TwoLayers& t) {
  const auto lame = [](const Material& m) {
    const double mu = m.E / (2.0 * (1.0 + m.nu)), la = m.E * m.nu / ((1.0 + m.nu) * (1.0 - 2.0 * m.nu));
    return std::pair{la, mu};
  };
  const auto [l1, m1] = lame(t.inner);
  const auto [l2, m2] = lame(t.outer);
  const double c = t.c;
  Eigen::Matrix4d M;  // unknowns A1, B1, A2, B2
  Eigen::Vector4d rhs(-p, 0.0, 0.0, 0.0);
  M << 2 * (l1 + m1), -2 * m1 / (a * a), 0, 0,
       0, 0, 2 * (l2 + m2), -2 * m2 / (b * b),
       c, 1 / c, -c, -1 / c,
       2 * (l1 + m1), -2 * m1 / (c * c), -2 * (l2 + m2), 2 * m2 / (c * c);
  const Eigen::Vector4d k = M.fullPivLu().solve(rhs);
  return r <= c ? k[0] * r + k[1] / r : k[2] * r + k[3] / r;
}

LameErrors lame_errors(int n_r, int n_theta, const TwoLayers* layers = nullptr) {
  const double a = 0.01, b = 0.02, p = 1e3;
  const Material mat{3e4, 0.3};
  TetMesh m = tube_mesh(a, b, 0.5 * std::numbers::pi, 0.002, n_r, n_theta, 1);
  const auto lame_ur = [&](double r, double, double, double, const Material& mm) {
    return layers ? two_layer_ur(r, a, b, p, *layers) : keyhole::fem::lame_ur(r, a, b, p, mm);
  };
  if (layers)
    for (std::size_t e = 0; e < m.tets.size(); ++e) {
      Vec3 centre = Vec3::Zero();
      for (std::int32_t i : m.tets[e]) centre += 0.25 * m.x[std::size_t(i)];
      m.region[e] = centre.head<2>().norm() < layers->c ? 0 : 1;
    }
  LinearProblem pr = linear_problem(m, mat);
  if (layers) pr.materials = {layers->inner, layers->outer};
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const auto k = static_cast<std::int32_t>(i);
    fix(pr, k, 2, 0.0);
    if (std::abs(m.x[i].x()) < 1e-12) fix(pr, k, 0, 0.0);
    if (std::abs(m.x[i].y()) < 1e-12) fix(pr, k, 1, 0.0);
  }
  std::vector<std::array<std::int32_t, 3>> bore;
  for (const auto& t : boundary(m)) {
    bool in = true;
    for (std::int32_t i : t) in = in && std::abs(m.x[i].head<2>().norm() - a) < 1e-12;
    if (in) bore.push_back(t);
  }
  add_pressure(pr.force, m.x, bore, p);
  const LinearSolution s = solve(pr);
  LameErrors e;
  if (!s.ok) return e;
  double worst = 0.0;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    const Eigen::Vector2d x = m.x[i].head<2>();
    const double ur = s.u[i].head<2>().dot(x.normalized());
    worst = std::max(worst, std::abs(ur - lame_ur(x.norm(), a, b, p, mat)));
  }
  e.nodal = worst / lame_ur(a, a, b, p, mat);
  // L2 by the 4-point rule of degree 2 in each tetrahedron: the element's field is
  // linear (its corners' displacements at the point's barycentric weights), the exact
  // one u_r(r) along the radius (taken beyond the bore where a chord cuts inside it)
  const auto exact = [&](const Vec3& x) {
    const Eigen::Vector2d q = x.head<2>();
    return Vec3(Vec3(q.x(), q.y(), 0.0).normalized() * lame_ur(q.norm(), a, b, p, mat));
  };
  constexpr double kA = 0.5854101966249685, kB = 0.1381966011250105;  // the rule's weights
  double err2 = 0.0, norm2 = 0.0;
  for (const auto& t : m.tets) {
    const double vol = six_volume(m.x[t[0]], m.x[t[1]], m.x[t[2]], m.x[t[3]]) / 6.0;
    for (int q = 0; q < 4; ++q) {
      Vec3 x = Vec3::Zero(), uh = Vec3::Zero();
      for (int c = 0; c < 4; ++c) {
        const double w = c == q ? kA : kB;
        x += w * m.x[t[c]];
        uh += w * s.u[t[c]];
      }
      const Vec3 u = exact(x);
      err2 += 0.25 * vol * (uh - u).squaredNorm();
      norm2 += 0.25 * vol * u.squaredNorm();
    }
  }
  e.l2 = std::sqrt(err2 / norm2);
  return e;
}

TEST(Linear, ThickCylinderUnderPressureIsLames) {
  // a = 10 mm, b = 20 mm, E = 30 kPa, nu = 0.3, p = 1 kPa; the error is the mesh's,
  // polygonal bore included, and falls as h^2
  const double coarse = lame_errors(8, 16).nodal, fine = lame_errors(16, 32).nodal;
  std::printf("Lamé cylinder, largest error of u_r relative to the bore's: %.3f %% (8 x 16), %.3f %% (16 x 32)\n",
              100 * coarse, 100 * fine);
  // within 1 % at 16 x 32 elements (radial x quarter circumference: h = 0.63 mm radially,
  // 2.8 degrees around), second order
  EXPECT_LT(fine, 0.01);
  EXPECT_GT(coarse / fine, 2.5);
}

TEST(Linear, TwoBondedLayersTakeTheirOwnMaterials) {
  // the cylinder's inner half soft (30 kPa, nu 0.3), its outer half four times as stiff
  // and more compressible (120 kPa, nu 0.2): regions per element, each its material
  const TwoLayers t{0.015, {3e4, 0.3}, {12e4, 0.2}};
  const double fine = lame_errors(16, 32, &t).nodal;
  // the exact field differs from the homogeneous one by far more than the tolerance
  const double a = 0.01, b = 0.02;
  const double homogeneous = std::abs(two_layer_ur(a, a, b, 1e3, t) / lame_ur(a, a, b, 1e3, {3e4, 0.3}) - 1.0);
  std::printf("two-layer cylinder: largest error of u_r %.3f %% of the bore's (16 x 32); the bore moves %.1f %% less "
              "than a homogeneous soft one\n",
              100 * fine, 100 * homogeneous);
  EXPECT_GT(homogeneous, 0.2);
  EXPECT_LT(fine, 0.01);
}

TEST(Linear, DisplacementErrorFallsAsHSquaredInL2) {
  // the same cylinder on three meshes, h halved twice (4 x 8, 8 x 16, 16 x 32 cells):
  // linear elements' displacement converges as h^2 in L2 (the bore's polygon with it)
  const LameErrors e[3] = {lame_errors(4, 8), lame_errors(8, 16), lame_errors(16, 32)};
  const double order[2] = {std::log2(e[0].l2 / e[1].l2), std::log2(e[1].l2 / e[2].l2)};
  std::printf("Lamé cylinder, L2 error of u: %.3e, %.3e, %.3e; observed order %.3f, %.3f\n", e[0].l2, e[1].l2,
              e[2].l2, order[0], order[1]);
  for (double o : order) EXPECT_NEAR(o, 2.0, 0.15);
  EXPECT_LT(e[2].l2, 0.01);
}

// a cantilever along z clamped at z = 0, a load P along -y spread over its free end by
// area; the end's mean deflection
double cantilever_tip(const Vec3& size, const Eigen::Vector3i& n, const Material& mat, double P) {
  const TetMesh m = box_mesh(size, n);
  LinearProblem pr = linear_problem(m, mat);
  for (std::size_t i = 0; i < m.x.size(); ++i)
    if (m.x[i].z() < 1e-12)
      for (int a = 0; a < 3; ++a) fix(pr, static_cast<std::int32_t>(i), a, 0.0);
  std::vector<std::array<std::int32_t, 3>> end;
  for (const auto& t : boundary(m)) {
    bool at = true;
    for (std::int32_t i : t) at = at && m.x[i].z() > size.z() - 1e-12;
    if (at) end.push_back(t);
  }
  // a unit pressure on the end gives each node its area share along -z: the same
  // shares, turned to -y and scaled to P
  std::vector<double> share(3 * m.x.size(), 0.0);
  add_pressure(share, m.x, end, 1.0 / (size.x() * size.y()));
  double mean = 0.0;
  int count = 0;
  for (std::size_t i = 0; i < m.x.size(); ++i) {
    pr.force[3 * i + 1] = P * share[3 * i + 2];  // the share is along -z
    if (m.x[i].z() > size.z() - 1e-12) ++count;
  }
  const LinearSolution s = solve(pr);
  for (std::size_t i = 0; i < m.x.size(); ++i)
    if (m.x[i].z() > size.z() - 1e-12) mean += s.u[i].y() / count;
  return -mean;
}

TEST(Linear, CantileverDeflectsAsBeamTheory) {
  // 10 x 10 x 100 mm, E = 30 kPa, nu = 0, 1 mN at the end: Timoshenko's deflection
  // P L^3 / (3 E I) + P L / (kappa G A), kappa = 5/6 (a rectangle, nu = 0)
  const Vec3 size(0.01, 0.01, 0.1);
  const Material mat{3e4, 0.0};
  const double P = 1e-3, I = size.x() * std::pow(size.y(), 3) / 12.0, A = size.x() * size.y();
  const double G = mat.E / (2.0 * (1.0 + mat.nu));
  const double exact = P * std::pow(size.z(), 3) / (3.0 * mat.E * I) + P * size.z() / (5.0 / 6.0 * G * A);
  const double coarse = cantilever_tip(size, {2, 2, 20}, mat, P), fine = cantilever_tip(size, {4, 4, 40}, mat, P),
               finer = cantilever_tip(size, {6, 6, 60}, mat, P);
  std::printf("cantilever end deflection / beam theory: %.4f (2 x 2 x 20), %.4f (4 x 4 x 40), %.4f (6 x 6 x 60)\n",
              coarse / exact, fine / exact, finer / exact);
  // Linear tetrahedra are too stiff in bending (shear locking): they approach beam
  // theory from below, at second order once the section has a few elements. Measured
  // further (too slow for a test): 0.9486 at 8 x 8 x 80, 0.9664 at 10 x 10 x 100,
  // 0.9764 at 12 x 12 x 120 (104 k tetrahedra), whose Richardson limit from 6 and 12 is
  // 0.998. Within 2 % of beam theory takes ~14 elements across the section; the
  // continuum tissue's bending (thin walls) wants quadratic elements or that fineness.
  EXPECT_LT(coarse, fine);
  EXPECT_LT(fine, finer);
  EXPECT_LT(finer, exact);
  const double order = std::log((exact - fine) / (exact - finer)) / std::log(6.0 / 4.0);
  std::printf("observed order from 4 to 6 elements across: %.2f\n", order);
  EXPECT_GT(order, 1.5);
  EXPECT_LT(std::abs(finer / exact - 1.0), 0.1);
}

}  // namespace
}  // namespace keyhole::fem
