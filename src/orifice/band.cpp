// The band Cholesky's kernels (band.hpp). Built with network.cpp's flags (no errno,
// no contraction) and cloned as it is, so that moving them here changed no bit.
#include "orifice/band.hpp"

#include <algorithm>
#include <cmath>

namespace keyhole::orifice::band {

// Right-looking (outer-product) band Cholesky: once row k of U is final it updates
// the triangle of the band below it, row by row, with contiguous axpys. The
// left-looking form took a dot product per entry, each waiting on the entry before it
// (a division and a reduction in a chain 3 n b long): 154 us a foam factor, where
// this takes about 50.
KEYHOLE_SIMD_CLONES bool cholesky(std::vector<double>& band, int n, int b, std::vector<double>& inv) {
  for (int k = 0; k < n; ++k) {
    double* Uk = row(band, b, k);
    if (!(Uk[k] > 0.0)) return false;
    const double l = std::sqrt(Uk[k]);
    Uk[k] = l;
    inv[k] = 1.0 / l;
    const int last = std::min(n - 1, k + b);
    for (int j = k + 1; j <= last; ++j) Uk[j] *= inv[k];
    // A(i, i..last) -= U(k, i) U(k, i..last)
    for (int i = k + 1; i <= last; ++i) axpy_minus(row(band, b, i) + i, Uk + i, Uk[i], last - i + 1);
  }
  return true;
}

// Both sweeps are chains, row after row: the entries the next row needs at once stay
// in registers (a vector load of a value just stored waits for the store), so each
// row waits on one multiply-subtract-multiply, the rest of its work overlapping.
KEYHOLE_SIMD_CLONES void solve(const std::vector<double>& band, const std::vector<double>& inv, int n, int b,
                               std::vector<double>& x) {
  const double* D = inv.data();
  double* X = x.data();
  if (n == 0) return;
  // U^T y = x, by columns of U^T: y[k], then its share out of x[k+1..]; x[k+1] is
  // carried in a register, the rest by axpy
  double carry = X[0];
  for (int k = 0; k < n; ++k) {
    const double* Uk = row(band, b, k);
    const double yk = carry * D[k];
    X[k] = yk;
    if (k == n - 1) break;
    carry = X[k + 1] - Uk[k + 1] * yk;
    const int last = std::min(n - 1, k + b);
    axpy_minus(X + k + 2, Uk + k + 2, yk, last - k - 1);
  }
  // U x = y, by rows: x[k+1..k+4] in registers (zero past the last row, where the
  // band's storage holds zeros too; b >= 4), the older entries by a dot product
  double x1 = 0.0, x2 = 0.0, x3 = 0.0, x4 = 0.0;
  for (int k = n - 1; k >= 0; --k) {
    const double* Uk = row(band, b, k);
    const int last = std::min(n - 1, k + b);
    double s = X[k];
    if (last > k + 4) s -= dot(Uk + k + 5, X + k + 5, last - k - 4);
    s -= (Uk[k + 4] * x4 + Uk[k + 3] * x3) + Uk[k + 2] * x2;
    const double xk = (s - Uk[k + 1] * x1) * D[k];
    X[k] = xk;
    x4 = x3, x3 = x2, x2 = x1, x1 = xk;
  }
}

// The rank-one updates run row by row of U together, each row read once for all of
// them; every entry sees the same operations, in the same order, as one update after
// the other.
KEYHOLE_SIMD_CLONES bool rank_updates(std::vector<double>& band, std::vector<double>& inv, int n, int b,
                                      double* const v[], int count, int p, double sign) {
  // an update that does not reach row k (v_r[k] = 0) is the identity there
  double c[3] = {1.0, 1.0, 1.0}, s[3] = {0.0, 0.0, 0.0}, ic[3] = {1.0, 1.0, 1.0}, ss[3] = {0.0, 0.0, 0.0};
  double* v0 = v[0];
  double* v1 = count > 1 ? v[1] : v[0];
  double* v2 = count > 2 ? v[2] : v[0];
  for (int k = p; k < n; ++k) {
    double* Uk = row(band, b, k);
    bool any = false, ok = true;
    for (int r = 0; r < count; ++r) {
      const double vk = v[r][k];
      c[r] = 1.0, s[r] = 0.0, ic[r] = 1.0, ss[r] = 0.0;
      if (vk == 0.0) continue;
      v[r][k] = 0.0;
      if (!ok) continue;
      const double ukk = Uk[k];
      const double r2 = ukk * ukk + sign * vk * vk;
      if (!(r2 > 1e-10 * ukk * ukk)) {
        ok = false;
        continue;
      }
      const double rr = std::sqrt(r2);
      c[r] = rr / ukk, s[r] = vk / ukk, ic[r] = 1.0 / c[r], ss[r] = sign * s[r];
      Uk[k] = rr;
      inv[k] = 1.0 / rr;
      any = true;
    }
    if (!ok) {
      for (int r = 0; r < count; ++r) std::fill(v[r] + k + 1, v[r] + n, 0.0);
      return false;
    }
    if (!any) continue;
    const int last = std::min(n - 1, k + b);
    if (count == 1) {
      for (int i = k + 1; i <= last; ++i) {
        const double l = (Uk[i] + ss[0] * v0[i]) * ic[0];
        v0[i] = c[0] * v0[i] - s[0] * l;
        Uk[i] = l;
      }
    } else {
      for (int i = k + 1; i <= last; ++i) {
        double l = (Uk[i] + ss[0] * v0[i]) * ic[0];
        v0[i] = c[0] * v0[i] - s[0] * l;
        l = (l + ss[1] * v1[i]) * ic[1];
        v1[i] = c[1] * v1[i] - s[1] * l;
        l = (l + ss[2] * v2[i]) * ic[2];
        v2[i] = c[2] * v2[i] - s[2] * l;
        Uk[i] = l;
      }
    }
  }
  return true;
}

}  // namespace keyhole::orifice::band
