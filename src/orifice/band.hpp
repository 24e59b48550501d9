// Band Cholesky of a symmetric positive definite matrix K = U^T U (n unknowns,
// half-bandwidth b >= 4), in place, with its solve and rank-one updates: the spring
// network's factor and preconditioner (network.cpp). Internal to orifice/.
//
// Storage: row k of the upper factor U (column k of L = U^T) holds U(k, j) for j in
// [k, k + b] at band[k b + j], contiguous, so the factor, both solves and the rank
// updates all walk memory in order; the buffer holds n (b + 1) doubles. Entries past
// the matrix's edge (j >= n) stay zero. Before factoring, the same places hold the
// upper triangle of K. Every function here is allocation-free.
#pragma once

#include <cstddef>
#include <cstring>
#include <vector>

namespace keyhole::orifice::band {

// The band kernels and the network's loops are compiled twice, for AVX2 and for
// baseline x86-64, and the loader picks one for the machine (GCC's function
// multiversioning); elsewhere, and under clang, the baseline build alone. With no
// fused multiply-add (the AVX2 target has none, and band.cpp and network.cpp are built
// with -ffp-contract=off) both give the same bits; -DKEYHOLE_NO_CLONES builds the
// baseline alone, which the ctest orifice.no_clones compares.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__ELF__) && !defined(KEYHOLE_NO_CLONES)
#define KEYHOLE_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define KEYHOLE_SIMD_CLONES
#endif

inline double* row(std::vector<double>& band, int b, int k) {
  return band.data() + static_cast<std::ptrdiff_t>(k) * b;
}
inline const double* row(const std::vector<double>& band, int b, int k) {
  return band.data() + static_cast<std::ptrdiff_t>(k) * b;
}

// Sixteen partial sums, kept as the lanes of four vectors: the additions pipeline and
// fill SIMD lanes instead of waiting on one another (a triangular solve is bound by
// the latency of its dot products, one row after another). The order of every
// addition is fixed by the lanes, not by the instruction set, and there is no fused
// multiply-add, so every clone gives bit-identical results.
typedef double Lanes4 __attribute__((vector_size(32)));

// s += a[0..3] * b[0..3] (the vectors pass by reference: by value they would change
// the calling convention between the clones)
inline void mac4(Lanes4& s, const double* a, const double* b) {
  Lanes4 x, y;
  std::memcpy(&x, a, sizeof x);
  std::memcpy(&y, b, sizeof y);
  s += x * y;
}

inline double dot(const double* a, const double* b, int n) {
  Lanes4 s0 = {0.0, 0.0, 0.0, 0.0}, s1 = s0, s2 = s0, s3 = s0;
  int k = 0;
  for (; k + 16 <= n; k += 16) {
    mac4(s0, a + k, b + k);
    mac4(s1, a + k + 4, b + k + 4);
    mac4(s2, a + k + 8, b + k + 8);
    mac4(s3, a + k + 12, b + k + 12);
  }
  for (; k + 4 <= n; k += 4) mac4(s0, a + k, b + k);
  const Lanes4 s = (s0 + s1) + (s2 + s3);
  double tail = 0.0;
  for (; k < n; ++k) tail += a[k] * b[k];
  return ((s[0] + s[1]) + (s[2] + s[3])) + tail;
}

// x[k] -= c y[k] for k < n (x and y do not overlap)
inline void axpy_minus(double* __restrict x, const double* __restrict y, double c, int n) {
  int k = 0;
  const Lanes4 cc = {c, c, c, c};
  for (; k + 4 <= n; k += 4) {
    Lanes4 v, w;
    std::memcpy(&v, x + k, sizeof v);
    std::memcpy(&w, y + k, sizeof w);
    v -= w * cc;
    std::memcpy(x + k, &v, sizeof v);
  }
  for (; k < n; ++k) x[k] -= y[k] * c;
}

// Factors K (its upper triangle in `band`) into U in place; `inv` (n entries) gets
// the reciprocals of U's diagonal, which the solves multiply by. False: K is not
// positive definite (a pivot <= 0; `band` is then partly factored).
bool cholesky(std::vector<double>& band, int n, int b, std::vector<double>& inv);

// U^T U x = x in place (x: n entries).
void solve(const std::vector<double>& band, const std::vector<double>& inv, int n, int b, std::vector<double>& x);

// U^T U + sign sum_r v_r v_r^T in place (sign +1 an update, -1 a downdate), for
// `count` (1 to 3) vectors v_r of n entries, each zero before index p and left zero
// (scratch). K's band must hold the change (v_r nonzero only in p..p+b). False: a
// downdate would lose positive definiteness (the caller refactors).
bool rank_updates(std::vector<double>& band, std::vector<double>& inv, int n, int b, double* const v[], int count,
                  int p, double sign);

}  // namespace keyhole::orifice::band
