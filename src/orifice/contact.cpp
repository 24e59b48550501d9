// The contact solve on a condensed wall (contact.hpp): the bound nodes' forces from
// the inverse of their compliance, Gauss-Seidel on the friction cones, contacts made
// and lost between passes.
#include "orifice/contact.hpp"

#include "core/text.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "orifice/orifice.hpp"

namespace keyhole::orifice {

Relaxation prony_series(double long_term_ratio, double creep_time, const std::vector<double>& weights,
                        const std::vector<double>& times) {
  Relaxation r;
  r.g_inf = long_term_ratio;
  if (!weights.empty()) {
    r.g = weights;
    r.tau = times;
    r.g_inf = 1.0;
    for (double g : weights) r.g_inf -= g;
  } else if (long_term_ratio < 1.0) {
    r.g = {1.0 - long_term_ratio};
    r.tau = {creep_time};
  }
  return r;
}

void prony_check(const std::string& block, const std::vector<double>& g, const std::vector<double>& tau,
                 std::vector<KeyProblem>& out) {
  if (g.empty() && tau.empty()) return;
  if (g.size() != tau.size())
    out.push_back({{block + ".relaxation_times", block + ".relaxation_weights"},
                   "needs one time per weight: " + std::to_string(tau.size()) + " times for " +
                       std::to_string(g.size()) + " weights",
                   {}});
  double sum = 0.0;
  for (double x : g) sum += x;
  if (!(sum < 1.0))
    out.push_back({{block + ".relaxation_weights"},
                   "the weights must sum to less than 1 (g_inf = 1 - their sum is the long-term stiffness), got " +
                       shortest(sum),
                   {}});
}

namespace {

// passes over the bound nodes' cones per contact set; a pass that slides no node ends
// the solve (cones hold to kConeTolerance)
constexpr int kMaxSweeps = 50;
// contact sets tried per step (a set is changed when a bound node is pulled on or a
// free one is reached)
constexpr int kMaxRounds = 8;
// a cone holds when |f_t| <= mu f_n (1 + this) + kForceFloor
constexpr double kConeTolerance = 1e-6;
constexpr double kForceFloor = 1e-10;  // N
// a free node binds when it is this far inside the shaft's surface
constexpr double kBindDepth = 1e-12;   // m
// bound-set updates before S is made again from C (their rounding stays far below
// the cone tolerance)
constexpr int kRefactorAfter = 64;
constexpr int kStiffnessEvery = 20;  // steps

inline Vec3 at3(const Eigen::VectorXd& v, int i) { return v.segment<3>(3 * i); }

Vec3 world(const Wall& s, int wi, const Shaft& sh) { return sh.W + sh.R * s.stick[std::size_t(wi)]; }

// The surface point of the shaft nearest to p (p itself behind W).
Vec3 on_surface(const Shaft& sh, const Vec3& p) {
  Vec3 at, n;
  double d = 0.0;
  if (!shaft_nearest(sh, p, at, n, d)) return p;
  return at + sh.radius * n;
}

Vec3 normal_at(const Shaft& sh, const Vec3& p) {
  Vec3 at, n;
  double d = 0.0;
  if (!shaft_nearest(sh, p, at, n, d)) return Vec3::Zero();
  return n;
}

// S (the bound nodes' stiffness) from C / g_eff, from scratch.
void factor(Wall& s, double geff) {
  const int nb = static_cast<int>(s.bound.size()), n = 3 * nb, ld = 3 * s.w;
  for (int b = 0; b < nb; ++b)
    for (int a = 0; a < nb; ++a)
      s.S.block<3, 3>(3 * a, 3 * b) = s.C.block<3, 3>(3 * s.bound[std::size_t(a)], 3 * s.bound[std::size_t(b)]) / geff;
  if (n > 0 && !spd_invert(s.S.data(), s.work.data(), n, ld)) {
    // not reachable for a tissue whose anchors hold it: keep the step defined by
    // letting every node go
    for (int wi : s.bound) s.bond[std::size_t(wi)] = Bond::open;
    s.bound.clear();
  }
  s.S_geff = geff;
  s.factored = true;
  s.since_factor = 0;
  ++s.factorizations;
}

// Binds wall node wi: S grows by its block, bordered (Schur complement of the new
// node, O(|bound|^2)). A node whose complement is not positive definite (not
// reachable) stays free.
bool bind(Wall& s, int wi, double geff) {
  const int nb = static_cast<int>(s.bound.size()), m = 3 * nb;
  for (int b = 0; b < nb; ++b) s.G.block<3, 3>(3 * b, 0) = s.C.block<3, 3>(3 * s.bound[std::size_t(b)], 3 * wi) / geff;
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < m; ++i) s.Z(i, k) = 0.0;
    for (int j = 0; j < m; ++j) {
      const double g = s.G(j, k);
      for (int i = 0; i < m; ++i) s.Z(i, k) += s.S(i, j) * g;
    }
  }
  Mat3 sc = s.C.block<3, 3>(3 * wi, 3 * wi) / geff;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      for (int i = 0; i < m; ++i) sc(r, c) -= s.G(i, r) * s.Z(i, c);
  const Eigen::LLT<Mat3> llt(0.5 * (sc + sc.transpose()));
  if (llt.info() != Eigen::Success) return false;
  const Mat3 si = llt.solve(Mat3::Identity());
  // Y = Z si; S += Y Z^T, the new column -Y, the new block si
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < m; ++i) s.G(i, k) = s.Z(i, 0) * si(0, k) + s.Z(i, 1) * si(1, k) + s.Z(i, 2) * si(2, k);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) s.S(i, j) += s.G(i, 0) * s.Z(j, 0) + s.G(i, 1) * s.Z(j, 1) + s.G(i, 2) * s.Z(j, 2);
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < m; ++i) s.S(i, m + k) = s.S(m + k, i) = -s.G(i, k);
  s.S.block<3, 3>(m, m) = si;
  s.bound.push_back(wi);
  ++s.since_factor;
  return true;
}

// Lets go of the node at bound position p: S loses its block (the inverse's
// downdate, O(|bound|^2)), the last bound node takes its place.
void unbind(Wall& s, int p) {
  const int nb = static_cast<int>(s.bound.size()), m = 3 * nb, q = 3 * p;
  const Mat3 pp = s.S.block<3, 3>(q, q);
  const Mat3 inv = pp.llt().solve(Mat3::Identity());
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < m; ++i) s.Z(i, k) = s.S(i, q + k);
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < m; ++i) s.G(i, k) = s.Z(i, 0) * inv(0, k) + s.Z(i, 1) * inv(1, k) + s.Z(i, 2) * inv(2, k);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) s.S(i, j) -= s.G(i, 0) * s.Z(j, 0) + s.G(i, 1) * s.Z(j, 1) + s.G(i, 2) * s.Z(j, 2);
  const int last = 3 * (nb - 1);
  if (q != last) {
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < m; ++i) std::swap(s.S(i, q + k), s.S(i, last + k));
    }
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < m; ++j) std::swap(s.S(q + k, j), s.S(last + k, j));
    }
  }
  s.bound[std::size_t(p)] = s.bound.back();
  s.bound.pop_back();
  ++s.since_factor;
}

// the bound nodes' forces for their points: lam_b = S (P - xf)
void bound_forces(Wall& s) {
  const int nb = static_cast<int>(s.bound.size()), m = 3 * nb;
  for (int b = 0; b < nb; ++b) {
    const int wi = s.bound[std::size_t(b)];
    s.rhs.segment<3>(3 * b) = s.P[std::size_t(wi)] - at3(s.xf, wi);
  }
  s.lam_b.head(m).noalias() = s.S.topLeftCorner(m, m) * s.rhs.head(m);
}

}  // namespace

bool shaft_nearest(const Shaft& sh, const Vec3& p, Vec3& at, Vec3& n, double& dist) {
  const double t = sh.u.dot(p - sh.W);
  if (t < 0.0) return false;
  at = sh.W + std::min(t, sh.length) * sh.u;
  const Vec3 r = p - at;
  dist = r.norm();
  if (!(dist > 0.0)) return false;
  n = r / dist;
  return true;
}

bool lu_solve(double* A, double* b, int n, int ld) {
  // Gaussian elimination with partial pivoting on [A | b], column-major
  for (int k = 0; k < n; ++k) {
    int p = k;
    double big = std::abs(A[static_cast<std::ptrdiff_t>(k) * ld + k]);
    for (int i = k + 1; i < n; ++i) {
      const double v = std::abs(A[static_cast<std::ptrdiff_t>(k) * ld + i]);
      if (v > big) big = v, p = i;
    }
    if (!(big > 0.0)) return false;
    if (p != k) {
      for (int j = k; j < n; ++j) std::swap(A[static_cast<std::ptrdiff_t>(j) * ld + k], A[static_cast<std::ptrdiff_t>(j) * ld + p]);
      std::swap(b[k], b[p]);
    }
    const double* ak = A + static_cast<std::ptrdiff_t>(k) * ld;
    const double inv = 1.0 / ak[k];
    for (int i = k + 1; i < n; ++i) A[static_cast<std::ptrdiff_t>(k) * ld + i] *= inv;
    for (int j = k + 1; j < n; ++j) {
      double* aj = A + static_cast<std::ptrdiff_t>(j) * ld;
      const double c = aj[k];
      for (int i = k + 1; i < n; ++i) aj[i] -= ak[i] * c;
    }
    for (int i = k + 1; i < n; ++i) b[i] -= ak[i] * b[k];
  }
  for (int k = n - 1; k >= 0; --k) {
    const double* ak = A + static_cast<std::ptrdiff_t>(k) * ld;
    b[k] /= ak[k];
    for (int i = 0; i < k; ++i) b[i] -= ak[i] * b[k];
  }
  return std::isfinite(b[0]) || n == 0;
}

bool spd_invert(double* M, double* T, int n, int ld) {
  // T = U, A = U^T U (upper triangle, column by column: every inner loop runs down a
  // contiguous column)
  for (int j = 0; j < n; ++j) {
    double* tj = T + static_cast<std::ptrdiff_t>(j) * ld;
    const double* mj = M + static_cast<std::ptrdiff_t>(j) * ld;
    for (int i = 0; i <= j; ++i) tj[i] = mj[i];
    for (int i = 0; i < j; ++i) {
      const double* ti = T + static_cast<std::ptrdiff_t>(i) * ld;
      double v = tj[i];
      for (int k = 0; k < i; ++k) v -= ti[k] * tj[k];
      tj[i] = v / ti[i];
    }
    double d = tj[j];
    for (int k = 0; k < j; ++k) d -= tj[k] * tj[k];
    if (!(d > 0.0)) return false;
    tj[j] = std::sqrt(d);
  }
  // T = V = U^-1 in place: column j of V is -V_jj V[0:j, 0:j] U[0:j, j]
  for (int j = 0; j < n; ++j) {
    double* tj = T + static_cast<std::ptrdiff_t>(j) * ld;
    const double vjj = 1.0 / tj[j];
    for (int k = 0; k < j; ++k) {
      const double* tk = T + static_cast<std::ptrdiff_t>(k) * ld;
      const double uk = tj[k];
      for (int i = 0; i < k; ++i) tj[i] += tk[i] * uk;
      tj[k] = tk[k] * uk;
    }
    for (int i = 0; i < j; ++i) tj[i] *= -vjj;
    tj[j] = vjj;
  }
  // M = V V^T, a sum of the columns' outer products (column k of V is zero below k)
  for (int j = 0; j < n; ++j) std::fill(M + static_cast<std::ptrdiff_t>(j) * ld, M + static_cast<std::ptrdiff_t>(j) * ld + n, 0.0);
  for (int k = 0; k < n; ++k) {
    const double* vk = T + static_cast<std::ptrdiff_t>(k) * ld;
    for (int l = 0; l <= k; ++l) {
      double* ml = M + static_cast<std::ptrdiff_t>(l) * ld;
      const double c = vk[l];
      for (int i = l; i <= k; ++i) ml[i] += vk[i] * c;
    }
  }
  for (int l = 0; l < n; ++l)
    for (int i = l + 1; i < n; ++i) M[static_cast<std::ptrdiff_t>(i) * ld + l] = M[static_cast<std::ptrdiff_t>(l) * ld + i];
  return true;
}

void wall_begin(Wall& s, int w, int arms) {
  const int n = 3 * w;
  s.w = w;
  s.C = Eigen::MatrixXd::Zero(n, n);
  s.S = Eigen::MatrixXd::Zero(n, n);
  s.work = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::VectorXd* v : {&s.xp, &s.lam_p, &s.C_lam_p, &s.lam, &s.u, &s.y_u, &s.xf, &s.rhs, &s.lam_b, &s.x})
    *v = Eigen::VectorXd::Zero(n);
  s.Q = Eigen::MatrixXd::Zero(n, arms);
  s.y_Q = Eigen::MatrixXd::Zero(n, arms);
  s.bond.assign(std::size_t(w), Bond::open);
  s.stick.assign(std::size_t(w), Vec3::Zero());
  s.slid.assign(std::size_t(w), 0);
  s.bound.clear();
  s.bound.reserve(std::size_t(w));
  s.P0.assign(std::size_t(w), Vec3::Zero());
  s.frozen.assign(std::size_t(w), 0);
  s.changed.assign(std::size_t(w), 0);
  s.G = Eigen::MatrixXd::Zero(n, 3);
  s.SG = Eigen::MatrixXd::Zero(n, 6);
  s.K.setZero();
  s.K_at = -1;
  s.Z = Eigen::MatrixXd::Zero(n, 3);
  s.P.assign(std::size_t(w), Vec3::Zero());
  s.N.assign(std::size_t(w), Vec3::Zero());
  s.E.assign(std::size_t(w), Vec3::Zero());
  s.D.assign(std::size_t(w), 0);
  s.T.assign(std::size_t(w), Eigen::Matrix<double, 3, 2>::Zero());
  s.Bc.assign(std::size_t(w), Eigen::Matrix<double, 2, 3>::Zero());
  s.M = Eigen::MatrixXd::Zero(2 * w, 2 * w);
  s.a = Eigen::VectorXd::Zero(2 * w);
  s.factored = false;
}

void wall_preload(Wall& s, const Eigen::MatrixXd& C, const Eigen::VectorXd& xp, const Eigen::VectorXd& lam_p) {
  s.C = C;
  s.xp = xp;
  s.x = xp;
  s.lam_p = lam_p;
  s.lam = lam_p;
  s.C_lam_p.noalias() = C * lam_p;
  s.u.setZero();
  s.Q.setZero();
  s.y_u.setZero();
  s.y_Q.setZero();
  s.bound.clear();
  for (int wi = 0; wi < s.w; ++wi)
    if (s.bond[std::size_t(wi)] != Bond::open) s.bound.push_back(wi);
  s.factored = false;
}

Load wall_step(const Relaxation& rel, const WallFriction& fr, const std::vector<double>& area, Wall& s,
               const Shaft& sh, double dt) {
  Load load;
  const int n = 3 * s.w, arms = rel.arms();
  // the arms' step: Q_i' = a_i Q_i + b_i g_i (u' - u), exact for u linear over the step
  double geff = rel.g_inf;
  double alpha[kMaxArms], beta[kMaxArms];
  for (int i = 0; i < arms; ++i) {
    const double x = dt / rel.tau[std::size_t(i)];
    alpha[i] = std::exp(-x);
    beta[i] = -std::expm1(-x) / x;
    geff += beta[i] * rel.g[std::size_t(i)];
  }
  // H = sum_i a_i Q_i - b_i g_i u; the wall where no force acts: xf = xp - (C lam_p + H) / g_eff
  for (int j = 0; j < n; ++j) {
    double h = 0.0;
    for (int i = 0; i < arms; ++i) h += alpha[i] * s.Q(j, i) - beta[i] * rel.g[std::size_t(i)] * s.u(j);
    s.xf(j) = s.xp(j) - (s.C_lam_p(j) + h) / geff;
  }
  // a new step (a change of dt), or enough updates for their rounding to matter
  if (!s.factored || s.S_geff != geff || s.since_factor >= kRefactorAfter) factor(s, geff);
  std::fill(s.slid.begin(), s.slid.end(), 0);
  std::fill(s.frozen.begin(), s.frozen.end(), 0);
  std::fill(s.changed.begin(), s.changed.end(), 0);
  for (int wi = 0; wi < s.w; ++wi) {
    s.P[std::size_t(wi)] = world(s, wi, sh);
    s.P0[std::size_t(wi)] = s.P[std::size_t(wi)];
    s.N[std::size_t(wi)] = normal_at(sh, s.P[std::size_t(wi)]);
  }
  for (int round = 0; round < kMaxRounds; ++round) {
    const int nb = static_cast<int>(s.bound.size());
    bound_forces(s);
    double fmax = 0.0;
    for (int b = 0; b < nb; ++b) fmax = std::max(fmax, s.lam_b.segment<3>(3 * b).dot(s.N[std::size_t(s.bound[std::size_t(b)])]));
    const double floor = kForceFloor + kConeTolerance * fr.mu_k * fmax;
    // friction: the nodes whose force leaves its cone join the sliders; the sliders
    // move together along the surface (one linear solve, two unknowns each) until
    // every slider's force is on the kinetic cone along its direction. A slider the
    // others' moves would drive backwards (its slip this step along its force, not
    // against it) sticks where it began the step, for the rest of the step: the set
    // only grows or freezes, so the passes end.
    bool clean = false;  // the last solve moved every slider
    for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
      bool joined = false;
      int nd = 0;
      for (int b = 0; b < nb; ++b) {
        const int wi = s.bound[std::size_t(b)];
        const Vec3& nrm = s.N[std::size_t(wi)];
        const Vec3 f = s.lam_b.segment<3>(3 * b);
        const double fn = f.dot(nrm);
        if (fn <= 0.0) continue;  // let go below
        const Vec3 ft = f - fn * nrm;
        const double tn = ft.norm();
        if (!s.slid[std::size_t(wi)] || s.frozen[std::size_t(wi)]) {
          const bool kinetic = s.slid[std::size_t(wi)] || s.bond[std::size_t(wi)] == Bond::sliding;
          const double mu = kinetic ? fr.mu_k : fr.mu_s;
          if (!(tn > mu * fn * (1.0 + kConeTolerance) + floor)) continue;
          s.slid[std::size_t(wi)] = 1;
          s.frozen[std::size_t(wi)] = 0;
          joined = true;
        }
        if (!(tn > 0.0)) continue;
        s.D[std::size_t(nd)] = b;
        s.E[std::size_t(nd)] = ft / tn;
        ++nd;
      }
      if (nd == 0 || (!joined && clean)) break;
      // rows of slider c: (T_c^T - mu_k e_c n_c^T) (lam_c + sum_d S_cd T_d a_d) = 0
      const int m2 = 2 * nd, ld = 2 * s.w;
      for (int c = 0; c < nd; ++c) {
        const int bc = s.D[std::size_t(c)];
        const Vec3& nc = s.N[std::size_t(s.bound[std::size_t(bc)])];
        const Vec3 t1 = nc.unitOrthogonal(), t2 = nc.cross(t1);
        Eigen::Matrix<double, 2, 3> B;
        B.row(0) = t1.transpose() - fr.mu_k * t1.dot(s.E[std::size_t(c)]) * nc.transpose();
        B.row(1) = t2.transpose() - fr.mu_k * t2.dot(s.E[std::size_t(c)]) * nc.transpose();
        s.T[std::size_t(c)] << t1, t2;
        s.Bc[std::size_t(c)] = B;
        const Eigen::Vector2d r = -B * s.lam_b.segment<3>(3 * bc);
        s.a(2 * c) = r(0), s.a(2 * c + 1) = r(1);
      }
      for (int d = 0; d < nd; ++d) {
        const int bd = s.D[std::size_t(d)];
        for (int c = 0; c < nd; ++c) {
          const Eigen::Matrix2d Mcd =
              s.Bc[std::size_t(c)] * s.S.block<3, 3>(3 * s.D[std::size_t(c)], 3 * bd) * s.T[std::size_t(d)];
          for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) s.M.data()[(2 * d + j) * ld + 2 * c + i] = Mcd(i, j);
        }
      }
      ++s.iterations;
      if (!lu_solve(s.M.data(), s.a.data(), m2, ld)) break;
      // a slider the solve would move along its force (backwards: its force has
      // fallen inside the kinetic cone) stays where it is and leaves the sliders
      clean = true;
      for (int d = 0; d < nd; ++d) {
        const int wi = s.bound[std::size_t(s.D[std::size_t(d)])];
        const Vec3 step = s.T[std::size_t(d)] * s.a.segment<2>(2 * d);
        if (step.dot(s.E[std::size_t(d)]) > 0.0) {
          s.frozen[std::size_t(wi)] = 1;
          clean = false;
          continue;
        }
        Vec3& P = s.P[std::size_t(wi)];
        P = on_surface(sh, P + step);
        s.N[std::size_t(wi)] = normal_at(sh, P);
      }
      bound_forces(s);
    }
    // contacts lost: the shaft would have to pull
    bool changed = false;
    for (int b = nb - 1; b >= 0; --b) {
      const int wi = s.bound[std::size_t(b)];
      if (s.lam_b.segment<3>(3 * b).dot(s.N[std::size_t(wi)]) < 0.0 && !s.changed[std::size_t(wi)]) {
        s.changed[std::size_t(wi)] = 1;
        s.bond[std::size_t(wi)] = Bond::open;
        s.slid[std::size_t(wi)] = 0;
        unbind(s, b);
        changed = true;
      }
    }
    if (changed) continue;
    // every wall node where these forces leave it; contacts made: a free node inside
    // the shaft binds where it lands on the surface, stuck
    s.x = s.xf;
    for (int b = 0; b < nb; ++b)
      s.x.noalias() += s.C.middleCols(3 * s.bound[std::size_t(b)], 3) * (s.lam_b.segment<3>(3 * b) / geff);
    for (int wi = 0; wi < s.w; ++wi) {
      if (s.bond[std::size_t(wi)] != Bond::open || s.changed[std::size_t(wi)]) continue;
      Vec3 at, nrm;
      double d = 0.0;
      if (shaft_nearest(sh, at3(s.x, wi), at, nrm, d) && d < sh.radius - kBindDepth) {
        s.changed[std::size_t(wi)] = 1;
        const Vec3 P = at + sh.radius * nrm;
        s.stick[std::size_t(wi)] = sh.R.transpose() * (P - sh.W);
        s.P[std::size_t(wi)] = s.P0[std::size_t(wi)] = P;
        s.N[std::size_t(wi)] = nrm;
        if (bind(s, wi, geff)) {
          s.bond[std::size_t(wi)] = Bond::stuck;
          changed = true;
        }
      }
    }
    if (!changed) break;
  }
  // the step's forces and positions; the bound nodes sit on their points
  const int nb = static_cast<int>(s.bound.size());
  s.lam.setZero();
  for (int b = 0; b < nb; ++b) {
    const int wi = s.bound[std::size_t(b)];
    const Vec3& P = s.P[std::size_t(wi)];
    const Vec3 f = s.lam_b.segment<3>(3 * b);
    s.lam.segment<3>(3 * wi) = f;
    s.x.segment<3>(3 * wi) = P;
    s.stick[std::size_t(wi)] = sh.R.transpose() * (P - sh.W);
    s.bond[std::size_t(wi)] = s.slid[std::size_t(wi)] ? Bond::sliding : Bond::stuck;
    load.F -= f;
    load.M_W += (P - sh.W).cross(-f);
    load.peak_pressure = std::max(load.peak_pressure, f.dot(s.N[std::size_t(wi)]) / area[std::size_t(wi)]);
    ++load.contacts;
  }
  // the load's stiffness against the shaft's motion, K = G^T S G (bound node b moves by
  // G_b (dW, dtheta) = dW - (P_b - W) x dtheta), renewed when the set changes and every
  // kStiffnessEvery steps: it only keeps the arm's step stable
  if (s.since_factor != s.K_at || s.K_age >= kStiffnessEvery) {
    const int m = 3 * nb;
    for (int k = 0; k < 6; ++k) {
      for (int i = 0; i < m; ++i) s.SG(i, k) = 0.0;
      for (int b = 0; b < nb; ++b) {
        const Vec3 r = s.P[std::size_t(s.bound[std::size_t(b)])] - sh.W;
        Vec3 g = Vec3::Zero();
        if (k < 3) g(k) = 1.0;
        else g = -r.cross(Vec3::Unit(k - 3));
        for (int c = 0; c < 3; ++c) {
          if (g(c) == 0.0) continue;
          for (int i = 0; i < m; ++i) s.SG(i, k) += s.S(i, 3 * b + c) * g(c);
        }
      }
    }
    s.K.setZero();
    for (int b = 0; b < nb; ++b) {
      const Vec3 r = s.P[std::size_t(s.bound[std::size_t(b)])] - sh.W;
      for (int k = 0; k < 6; ++k) {
        const Vec3 f = s.SG.block<3, 1>(3 * b, k);
        s.K.block<3, 1>(0, k) += f;
        s.K.block<3, 1>(3, k) += r.cross(f);
      }
    }
    s.K = (0.5 * (s.K + s.K.transpose())).eval();
    s.K_at = s.since_factor;
    s.K_age = 0;
  }
  ++s.K_age;
  load.has_stiffness = nb > 0;
  load.stiffness = s.K;
  // the arms, on the wall and in force space (y' = (lam - lam_p - y_H) / g_eff)
  for (int j = 0; j < n; ++j) {
    const double u1 = s.x(j) - s.xp(j), du = u1 - s.u(j);
    double yh = 0.0;
    for (int i = 0; i < arms; ++i) yh += alpha[i] * s.y_Q(j, i) - beta[i] * rel.g[std::size_t(i)] * s.y_u(j);
    const double y1 = (s.lam(j) - s.lam_p(j) - yh) / geff, dy = y1 - s.y_u(j);
    for (int i = 0; i < arms; ++i) {
      const double gb = beta[i] * rel.g[std::size_t(i)];
      s.Q(j, i) = alpha[i] * s.Q(j, i) + gb * du;
      s.y_Q(j, i) = alpha[i] * s.y_Q(j, i) + gb * dy;
    }
    s.u(j) = u1;
    s.y_u(j) = y1;
  }
  return load;
}

double wall_energy(const Relaxation& rel, const Wall& s) {
  // U = lam_p . u + g_inf y_u^T C y_u / 2 + sum_i y_Qi^T C y_Qi / (2 g_i): the arms'
  // state Q_i = C_all y_Qi holds Q_i^T K Q_i / (2 g_i), K the tangent
  double e = s.lam_p.dot(s.u) + 0.5 * rel.g_inf * s.y_u.dot(s.C * s.y_u);
  for (int i = 0; i < rel.arms(); ++i) e += 0.5 * s.y_Q.col(i).dot(s.C * s.y_Q.col(i)) / rel.g[std::size_t(i)];
  return e;
}

}  // namespace keyhole::orifice
