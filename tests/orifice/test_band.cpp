// The band Cholesky (orifice/band.hpp) against Eigen's dense LLT: the factor, the
// solve and the rank updates, on random symmetric positive definite band matrices.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <random>
#include <vector>

#include "orifice/band.hpp"

namespace keyhole::testing {
namespace {

namespace band = orifice::band;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// relative, in the Frobenius norm: these are well conditioned (diagonally dominant),
// and every check here passes at 1e-14
constexpr double kTol = 1e-13;

// A random SPD matrix with half-bandwidth b: random entries within the band, the
// diagonal raised to dominate each row (condition number of order ten).
MatrixXd random_band(int n, int b, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MatrixXd A = MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j <= std::min(n - 1, i + b); ++j) A(i, j) = A(j, i) = u(rng);
  for (int i = 0; i < n; ++i) A(i, i) = A.row(i).cwiseAbs().sum() + 0.5 + 0.5 * (u(rng) + 1.0);
  return A;
}

// the upper triangle of A in the band's storage (n (b + 1) doubles, zeros elsewhere)
std::vector<double> to_band(const MatrixXd& A, int b) {
  const int n = static_cast<int>(A.rows());
  std::vector<double> s(static_cast<std::size_t>(n) * (b + 1), 0.0);
  for (int i = 0; i < n; ++i)
    for (int j = i; j <= std::min(n - 1, i + b); ++j) band::row(s, b, i)[j] = A(i, j);
  return s;
}

MatrixXd from_band(const std::vector<double>& s, int n, int b) {
  MatrixXd U = MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i; j <= std::min(n - 1, i + b); ++j) U(i, j) = band::row(s, b, i)[j];
  return U;
}

struct Shape {
  int n, b;
};
// from one unknown to the rectal network's size order; b = 4 is the smallest the
// solve allows, 8 and 12 are the foam's and the rectal's kind, 20 wider than both
const Shape kShapes[] = {{1, 4}, {3, 4}, {5, 4}, {17, 4}, {40, 8}, {97, 12}, {150, 20}, {300, 8}, {21, 20}};

TEST(Band, FactorMatchesDenseLLT) {
  std::mt19937 rng(7);
  for (const Shape& sh : kShapes) {
    const MatrixXd A = random_band(sh.n, sh.b, rng);
    std::vector<double> s = to_band(A, sh.b), inv(sh.n, 0.0);
    ASSERT_TRUE(band::cholesky(s, sh.n, sh.b, inv)) << sh.n << " " << sh.b;
    const Eigen::LLT<MatrixXd> llt(A);
    ASSERT_EQ(llt.info(), Eigen::Success);
    const MatrixXd U = from_band(s, sh.n, sh.b), Ud = llt.matrixU();
    EXPECT_LE((U - Ud).norm(), kTol * Ud.norm()) << sh.n << " " << sh.b;
    for (int i = 0; i < sh.n; ++i) EXPECT_EQ(inv[i], 1.0 / U(i, i));
    // past the band (and past the matrix's edge) the storage stays zero
    for (int i = 0; i < sh.n; ++i)
      for (int j = sh.n; j <= i + sh.b; ++j) EXPECT_EQ(band::row(s, sh.b, i)[j], 0.0);
  }
}

TEST(Band, SolveMatchesDenseLLT) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const Shape& sh : kShapes) {
    const MatrixXd A = random_band(sh.n, sh.b, rng);
    std::vector<double> s = to_band(A, sh.b), inv(sh.n, 0.0);
    ASSERT_TRUE(band::cholesky(s, sh.n, sh.b, inv));
    const Eigen::LLT<MatrixXd> llt(A);
    for (int rep = 0; rep < 3; ++rep) {
      VectorXd rhs(sh.n);
      for (int i = 0; i < sh.n; ++i) rhs[i] = u(rng);
      std::vector<double> x(rhs.data(), rhs.data() + sh.n);
      band::solve(s, inv, sh.n, sh.b, x);
      const VectorXd xd = llt.solve(rhs);
      const VectorXd xb = Eigen::Map<const VectorXd>(x.data(), sh.n);
      EXPECT_LE((xb - xd).norm(), kTol * xd.norm()) << sh.n << " " << sh.b;
      EXPECT_LE((A * xb - rhs).norm(), kTol * rhs.norm()) << sh.n << " " << sh.b;
    }
  }
}

TEST(Band, NotPositiveDefiniteIsRefused) {
  std::mt19937 rng(3);
  MatrixXd A = random_band(30, 8, rng);
  A(17, 17) = -1.0;
  std::vector<double> s = to_band(A, 8), inv(30, 0.0);
  EXPECT_FALSE(band::cholesky(s, 30, 8, inv));
  std::vector<double> z(5 * 9, 0.0), zinv(5, 0.0);
  EXPECT_FALSE(band::cholesky(z, 5, 8, zinv));  // a zero pivot
}

// v_r of one node's block (three entries from p, as a contact's are), each update
// or downdate against the LLT of the changed matrix; then the updates undone
TEST(Band, RankUpdatesMatchDenseLLT) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const Shape& sh : kShapes) {
    if (sh.n < 3) continue;
    for (int count = 1; count <= 3; ++count) {
      const MatrixXd A = random_band(sh.n, sh.b, rng);
      std::vector<double> s = to_band(A, sh.b), inv(sh.n, 0.0);
      ASSERT_TRUE(band::cholesky(s, sh.n, sh.b, inv));
      const int p = std::uniform_int_distribution<int>(0, sh.n - 3)(rng);
      std::vector<VectorXd> dirs;
      for (int r = 0; r < count; ++r) {
        VectorXd d = VectorXd::Zero(sh.n);
        for (int i = 0; i < 3; ++i) d[p + i] = u(rng);
        dirs.push_back(d);
      }
      std::vector<double> scratch(static_cast<std::size_t>(3) * sh.n, 0.0);
      double* v[3] = {scratch.data(), scratch.data() + sh.n, scratch.data() + 2 * sh.n};
      const auto load = [&] {
        for (int r = 0; r < count; ++r)
          for (int i = 0; i < 3; ++i) v[r][p + i] = dirs[r][p + i];
      };
      MatrixXd K = A;
      for (int r = 0; r < count; ++r) K += dirs[r] * dirs[r].transpose();
      load();
      ASSERT_TRUE(band::rank_updates(s, inv, sh.n, sh.b, v, count, p, 1.0));
      for (double e : scratch) ASSERT_EQ(e, 0.0);  // left zero for the next update
      const MatrixXd Ud = Eigen::LLT<MatrixXd>(K).matrixU();
      MatrixXd U = from_band(s, sh.n, sh.b);
      EXPECT_LE((U - Ud).norm(), kTol * Ud.norm()) << sh.n << " " << sh.b << " count " << count;
      for (int i = 0; i < sh.n; ++i) EXPECT_DOUBLE_EQ(inv[i], 1.0 / U(i, i));
      // the downdate back to A
      load();
      ASSERT_TRUE(band::rank_updates(s, inv, sh.n, sh.b, v, count, p, -1.0));
      for (double e : scratch) ASSERT_EQ(e, 0.0);
      const MatrixXd U0 = Eigen::LLT<MatrixXd>(A).matrixU();
      U = from_band(s, sh.n, sh.b);
      EXPECT_LE((U - U0).norm(), kTol * U0.norm()) << sh.n << " " << sh.b << " count " << count;
      // and the solve with the updated factor
      VectorXd rhs(sh.n);
      for (int i = 0; i < sh.n; ++i) rhs[i] = u(rng);
      std::vector<double> x(rhs.data(), rhs.data() + sh.n);
      band::solve(s, inv, sh.n, sh.b, x);
      const VectorXd xd = Eigen::LLT<MatrixXd>(A).solve(rhs);
      EXPECT_LE((Eigen::Map<const VectorXd>(x.data(), sh.n) - xd).norm(), kTol * xd.norm());
    }
  }
}

TEST(Band, DowndateThatLosesDefinitenessIsRefused) {
  std::mt19937 rng(9);
  const int n = 24, b = 8, p = 6;
  const MatrixXd A = random_band(n, b, rng);
  std::vector<double> s = to_band(A, b), inv(n, 0.0);
  ASSERT_TRUE(band::cholesky(s, n, b, inv));
  // removing more than A holds along e_p: A - 4 A(p, p) e_p e_p^T is indefinite
  std::vector<double> scratch(n, 0.0);
  double* v[1] = {scratch.data()};
  scratch[p] = 2.0 * std::sqrt(A(p, p));
  EXPECT_FALSE(band::rank_updates(s, inv, n, b, v, 1, p, -1.0));
  for (double e : scratch) EXPECT_EQ(e, 0.0);  // still left zero
}

}  // namespace
}  // namespace keyhole::testing
