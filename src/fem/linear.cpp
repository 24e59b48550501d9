#include "fem/linear.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Cholesky>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

namespace keyhole::fem {

LinearProblem linear_problem(const TetMesh& mesh, const Material& m) {
  LinearProblem p;
  p.mesh = &mesh;
  int regions = 1;
  for (std::int32_t r : mesh.region) regions = std::max(regions, r + 1);
  p.materials.assign(static_cast<std::size_t>(regions), m);
  p.fixed.assign(3 * mesh.x.size(), std::numeric_limits<double>::quiet_NaN());
  p.force.assign(3 * mesh.x.size(), 0.0);
  return p;
}

void fix(LinearProblem& p, std::int32_t i, int axis, double value) {
  p.fixed[static_cast<std::size_t>(3 * i + axis)] = value;
}

namespace {

using Factor = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>>;

// The free unknowns numbered in order (-1: prescribed); their count in nf.
std::vector<int> free_unknowns(const LinearProblem& p, int& nf) {
  std::vector<int> free(p.fixed.size(), -1);
  nf = 0;
  for (std::size_t d = 0; d < p.fixed.size(); ++d)
    if (std::isnan(p.fixed[d])) free[d] = nf++;
  return free;
}

// unknown a (0..11) of tetrahedron t
inline std::size_t unknown(const std::array<std::int32_t, 4>& t, int a) {
  return static_cast<std::size_t>(3 * t[static_cast<std::size_t>(a / 3)] + a % 3);
}

// The element matrices ke(e) summed on the free unknowns.
template <class ElementMatrix>
Eigen::SparseMatrix<double> assemble_free(const TetMesh& mesh, const std::vector<int>& free, int nf, ElementMatrix ke) {
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(mesh.tets.size() * 144);
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const Mat12 k = ke(e);
    const auto& t = mesh.tets[e];
    for (int a = 0; a < 12; ++a) {
      const int fa = free[unknown(t, a)];
      if (fa < 0) continue;
      for (int b = 0; b < 12; ++b)
        if (const int fb = free[unknown(t, b)]; fb >= 0) entries.emplace_back(fa, fb, k(a, b));
    }
  }
  Eigen::SparseMatrix<double> K(nf, nf);
  K.setFromTriplets(entries.begin(), entries.end());
  return K;
}

// K v over every unknown, element by element
std::vector<double> apply(const TetMesh& mesh, const std::vector<Mat12>& ke, const std::vector<double>& v) {
  std::vector<double> out(v.size(), 0.0);
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const auto& t = mesh.tets[e];
    Eigen::Matrix<double, 12, 1> ve;
    for (int a = 0; a < 12; ++a) ve[a] = v[unknown(t, a)];
    const Eigen::Matrix<double, 12, 1> fe = ke[e] * ve;
    for (int a = 0; a < 12; ++a) out[unknown(t, a)] += fe[a];
  }
  return out;
}

std::vector<Mat12> hooke_elements(const LinearProblem& p) {
  const TetMesh& mesh = *p.mesh;
  std::vector<Mat12> ke(mesh.tets.size());
  for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
    const auto& t = mesh.tets[e];
    ke[e] = tet_stiffness({mesh.x[t[0]], mesh.x[t[1]], mesh.x[t[2]], mesh.x[t[3]]},
                          p.materials[static_cast<std::size_t>(mesh.region[e])]);
  }
  return ke;
}

}  // namespace

LinearSolution solve(const LinearProblem& p) {
  const TetMesh& mesh = *p.mesh;
  int nf = 0;
  const std::vector<int> free = free_unknowns(p, nf);
  const std::vector<Mat12> ke = hooke_elements(p);
  const Factor ldlt(assemble_free(mesh, free, nf, [&](std::size_t e) { return ke[e]; }));
  LinearSolution s;
  s.u.assign(mesh.x.size(), Vec3::Zero());
  s.reaction.assign(mesh.x.size(), Vec3::Zero());
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return s;
  // the prescribed displacements move to the right-hand side: f - K u_p
  std::vector<double> u(p.fixed.size(), 0.0);
  for (std::size_t d = 0; d < u.size(); ++d)
    if (free[d] < 0) u[d] = p.fixed[d];
  const std::vector<double> Kup = apply(mesh, ke, u);
  Eigen::VectorXd rhs(nf);
  for (std::size_t d = 0; d < u.size(); ++d)
    if (free[d] >= 0) rhs[free[d]] = p.force[d] - Kup[d];
  const Eigen::VectorXd y = ldlt.solve(rhs);
  for (std::size_t d = 0; d < u.size(); ++d)
    if (free[d] >= 0) u[d] = y[free[d]];
  // reactions: K u - f at the prescribed unknowns
  const std::vector<double> Ku = apply(mesh, ke, u);
  for (std::size_t d = 0; d < u.size(); ++d) {
    s.u[d / 3][static_cast<int>(d % 3)] = u[d];
    if (free[d] < 0) s.reaction[d / 3][static_cast<int>(d % 3)] = Ku[d] - p.force[d];
  }
  s.ok = true;
  return s;
}

bool element_forces(Law law, const std::array<Vec3, 4>& X, const Mat12& K0, const std::array<Vec3, 4>& x,
                    const Material& m, Eigen::Matrix<double, 12, 1>& f) {
  if (!(six_volume(x[0], x[1], x[2], x[3]) > 0.0)) return false;
  f = law == Law::neo_hookean ? neo_hookean_forces(X, x, m) : corotational_forces(X, K0, x);
  return true;
}

namespace {
// the element's rotation: F's polar decomposition's
Mat3 rotation_of(const std::array<Vec3, 4>& X, const Mat12&, const std::array<Vec3, 4>& x) {
  return polar_rotation(deformation_gradient(X, x));
}
}  // namespace

Mat12 element_tangent(Law law, const std::array<Vec3, 4>& X, const Mat12& K0, const std::array<Vec3, 4>& x,
                      const Material& m) {
  if (law == Law::neo_hookean) return neo_hookean_tangent(X, x, m);
  const Mat3 R = rotation_of(X, K0, x);
  Mat12 K;
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) K.block<3, 3>(3 * a, 3 * b) = R * K0.block<3, 3>(3 * a, 3 * b) * R.transpose();
  return K;
}

double element_energy(Law law, const std::array<Vec3, 4>& X, const Mat12& K0, const std::array<Vec3, 4>& x,
                      const Material& m) {
  if (!(six_volume(x[0], x[1], x[2], x[3]) > 0.0)) return std::numeric_limits<double>::infinity();
  if (law == Law::neo_hookean) return neo_hookean_energy(X, x, m);
  const Mat3 R = rotation_of(X, K0, x);
  Eigen::Matrix<double, 12, 1> d;
  for (int a = 0; a < 4; ++a)
    d.segment<3>(3 * a) = R.transpose() * x[static_cast<std::size_t>(a)] - X[static_cast<std::size_t>(a)];
  return 0.5 * d.dot(K0 * d);
}

std::vector<Mat12> rest_stiffness(const LinearProblem& p) { return hooke_elements(p); }

namespace {
std::array<Vec3, 4> corners(const std::array<std::int32_t, 4>& t, const std::vector<Vec3>& at) {
  return std::array<Vec3, 4>{at[t[0]], at[t[1]], at[t[2]], at[t[3]]};
}
}  // namespace

double strain_energy(const LinearProblem& p, Law law, const std::vector<Mat12>& ke, const std::vector<Vec3>& x) {
  const TetMesh& mesh = *p.mesh;
  double e = 0.0;
  for (std::size_t k = 0; k < mesh.tets.size(); ++k)
    e += element_energy(law, corners(mesh.tets[k], mesh.x), ke[k], corners(mesh.tets[k], x),
                        p.materials[static_cast<std::size_t>(mesh.region[k])]);
  return e;
}

LinearSolution solve_neo_hookean(const LinearProblem& p, int steps, double tolerance) {
  return solve_static(p, Law::neo_hookean, std::vector<Mat12>(p.mesh->tets.size(), Mat12::Zero()), steps, tolerance);
}

LinearSolution solve_static(const LinearProblem& p, Law law, const std::vector<Mat12>& ke, int steps,
                            double tolerance, const std::vector<Vec3>* start) {
  const TetMesh& mesh = *p.mesh;
  const int n = static_cast<int>(3 * mesh.x.size());
  int nf = 0;
  const std::vector<int> free = free_unknowns(p, nf);
  std::vector<Vec3> x = start ? *start : mesh.x;
  if (start) steps = 1;
  const auto material = [&](std::size_t e) { return p.materials[static_cast<std::size_t>(mesh.region[e])]; };
  // the internal forces at x, 3 per node; false when an element is inverted
  const auto internal = [&](const std::vector<Vec3>& at, std::vector<double>& f) {
    std::fill(f.begin(), f.end(), 0.0);
    Eigen::Matrix<double, 12, 1> fe;
    for (std::size_t e = 0; e < mesh.tets.size(); ++e) {
      const auto& t = mesh.tets[e];
      if (!element_forces(law, corners(t, mesh.x), ke[e], corners(t, at), material(e), fe)) return false;
      for (int a = 0; a < 12; ++a) f[unknown(t, a)] += fe[a];
    }
    return true;
  };
  LinearSolution s;
  std::vector<double> f(static_cast<std::size_t>(n));
  double scale = 0.0;
  for (double v : p.force) scale = std::max(scale, std::abs(v));
  // the corotational tangent leaves the rotation's variation out: more iterations
  const int iterations = law == Law::neo_hookean ? 40 : 200;
  for (int step = 1; step <= steps; ++step) {
    const double load = static_cast<double>(step) / steps;
    for (int d = 0; d < n; ++d)
      if (free[static_cast<std::size_t>(d)] < 0)
        x[static_cast<std::size_t>(d / 3)][d % 3] = mesh.x[static_cast<std::size_t>(d / 3)][d % 3] + load * p.fixed[static_cast<std::size_t>(d)];
    bool converged = false;
    for (int it = 0; it < iterations && !converged; ++it) {
      if (!internal(x, f)) return s;
      Eigen::VectorXd r(nf);
      double worst = 0.0;
      for (int d = 0; d < n; ++d) {
        const int fd = free[static_cast<std::size_t>(d)];
        if (fd < 0) continue;
        r[fd] = f[static_cast<std::size_t>(d)] + load * p.force[static_cast<std::size_t>(d)];
        worst = std::max(worst, std::abs(r[fd]));
      }
      for (int d = 0; d < n; ++d) scale = std::max(scale, std::abs(f[static_cast<std::size_t>(d)]));
      if (worst <= tolerance * std::max(scale, 1e-300)) {
        converged = true;
        break;
      }
      const Eigen::SparseMatrix<double> K = assemble_free(mesh, free, nf, [&](std::size_t e) {
        return element_tangent(law, corners(mesh.tets[e], mesh.x), ke[e], corners(mesh.tets[e], x), material(e));
      });
      const Factor ldlt(K);
      if (ldlt.info() != Eigen::Success) return s;
      const Eigen::VectorXd du = ldlt.solve(r);
      // K du = r (r the out-of-balance force): step along du, halved while an element
      // would invert
      for (double a = 1.0; a > 1e-3; a *= 0.5) {
        std::vector<Vec3> trial = x;
        for (int d = 0; d < n; ++d) {
          const int fd = free[static_cast<std::size_t>(d)];
          if (fd >= 0) trial[static_cast<std::size_t>(d / 3)][d % 3] += a * du[fd];
        }
        if (internal(trial, f)) {
          x = trial;
          break;
        }
      }
    }
    if (!converged) return s;
  }
  s.u.resize(mesh.x.size());
  s.reaction.assign(mesh.x.size(), Vec3::Zero());
  for (std::size_t i = 0; i < mesh.x.size(); ++i) s.u[i] = x[i] - mesh.x[i];
  internal(x, f);
  // the reaction: what holds a prescribed coordinate, -(internal + applied)
  for (int d = 0; d < n; ++d)
    if (free[static_cast<std::size_t>(d)] < 0)
      s.reaction[static_cast<std::size_t>(d / 3)][d % 3] = -(f[static_cast<std::size_t>(d)] + p.force[static_cast<std::size_t>(d)]);
  s.ok = true;
  return s;
}

// The factor orders the wall's unknowns last, the rest by AMD: the factor's trailing
// block is then the Schur complement of the rest (K_ww - K_wr K_rr^-1 K_rw = L_ww D_w
// L_wwᵀ), whose inverse is the wall's compliance: one dense inverse of the wall's
// size instead of a solve per wall coordinate.
struct Tangent::Impl {
  std::vector<int> free;
  int nf = 0;
  std::vector<std::int32_t> wall;
  std::vector<int> pos;  // free unknown -> its place in the factor's order
  int n_rest = 0;        // the factor's unknowns before the wall's
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::NaturalOrdering<int>> ldlt;
  bool ok = false;
};

Tangent::Tangent(const LinearProblem& p, Law law, const std::vector<Mat12>& ke, const std::vector<Vec3>& x,
                 const std::vector<std::int32_t>& wall)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const TetMesh& mesh = *p.mesh;
  m.free = free_unknowns(p, m.nf);
  m.wall = wall;
  const Eigen::SparseMatrix<double> K = assemble_free(mesh, m.free, m.nf, [&](std::size_t e) {
    return element_tangent(law, corners(mesh.tets[e], mesh.x), ke[e], corners(mesh.tets[e], x),
                           p.materials[static_cast<std::size_t>(mesh.region[e])]);
  });
  // the wall's free unknowns, in the wall's order, go last
  std::vector<int> last(static_cast<std::size_t>(m.nf), -1);
  int nw = 0;
  for (std::int32_t i : wall)
    for (int r = 0; r < 3; ++r)
      if (const int f = m.free[3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(r)]; f >= 0 && last[f] < 0)
        last[static_cast<std::size_t>(f)] = nw++;
  m.n_rest = m.nf - nw;
  std::vector<int> rest_index(static_cast<std::size_t>(m.nf), -1), rest_of;
  for (int f = 0; f < m.nf; ++f)
    if (last[static_cast<std::size_t>(f)] < 0) {
      rest_index[static_cast<std::size_t>(f)] = static_cast<int>(rest_of.size());
      rest_of.push_back(f);
    }
  // AMD on the rest's block
  std::vector<Eigen::Triplet<double>> t;
  for (int c = 0; c < K.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(K, c); it; ++it) {
      const int a = rest_index[static_cast<std::size_t>(it.row())], b = rest_index[static_cast<std::size_t>(c)];
      if (a >= 0 && b >= 0) t.emplace_back(a, b, it.value());
    }
  Eigen::SparseMatrix<double> Krr(m.n_rest, m.n_rest);
  Krr.setFromTriplets(t.begin(), t.end());
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> amd_inv;
  Eigen::AMDOrdering<int>()(Krr, amd_inv);
  const Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> amd = amd_inv.inverse();
  m.pos.assign(static_cast<std::size_t>(m.nf), 0);
  for (int f = 0; f < m.nf; ++f)
    m.pos[static_cast<std::size_t>(f)] = last[static_cast<std::size_t>(f)] >= 0
                                             ? m.n_rest + last[static_cast<std::size_t>(f)]
                                             : (m.n_rest > 0 ? amd.indices()[rest_index[static_cast<std::size_t>(f)]] : 0);
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P(m.nf);
  for (int f = 0; f < m.nf; ++f) P.indices()[f] = m.pos[static_cast<std::size_t>(f)];
  Eigen::SparseMatrix<double> Kp(m.nf, m.nf);
  Kp = K.selfadjointView<Eigen::Lower>().twistedBy(P);
  m.ldlt.compute(Kp);
  m.ok = m.ldlt.info() == Eigen::Success && m.nf > 0 && m.ldlt.vectorD().minCoeff() > 0.0;
}

Tangent::~Tangent() = default;

bool Tangent::ok() const { return impl_->ok; }

Eigen::Index Tangent::scratch() const { return 2 * static_cast<Eigen::Index>(impl_->nf); }

void Tangent::solve(const std::vector<double>& f, std::vector<double>& u, Eigen::VectorXd& work) const {
  // Eigen's own solve permutes in place through a temporary: the order by hand, the
  // triangular solves Eigen's (in place, no allocation)
  const Impl& m = *impl_;
  const int nf = m.nf;
  auto a = work.head(nf);
  for (std::size_t d = 0; d < f.size(); ++d)
    if (const int fd = m.free[d]; fd >= 0) a[m.pos[static_cast<std::size_t>(fd)]] = f[d];
  m.ldlt.matrixL().solveInPlace(a);
  a.array() /= m.ldlt.vectorD().array();
  m.ldlt.matrixU().solveInPlace(a);
  for (std::size_t d = 0; d < f.size(); ++d) {
    const int fd = m.free[d];
    u[d] = fd >= 0 ? a[m.pos[static_cast<std::size_t>(fd)]] : 0.0;
  }
}

Eigen::MatrixXd Tangent::compliance() const {
  const Impl& m = *impl_;
  const int w = static_cast<int>(m.wall.size());
  if (!m.ok) return {};
  const int nw = m.nf - m.n_rest;
  // the trailing block of the unit-lower factor, and the Schur complement from it
  const Eigen::SparseMatrix<double>& L = m.ldlt.matrixL().nestedExpression();
  Eigen::MatrixXd Lw = Eigen::MatrixXd::Identity(nw, nw);
  for (int c = m.n_rest; c < m.nf; ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, c); it; ++it)
      if (it.row() > c) Lw(it.row() - m.n_rest, c - m.n_rest) = it.value();
  const Eigen::MatrixXd S = Lw * m.ldlt.vectorD().tail(nw).asDiagonal() * Lw.transpose();
  const Eigen::MatrixXd Sinv = S.llt().solve(Eigen::MatrixXd::Identity(nw, nw));
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(3 * w, 3 * w);
  for (int i = 0; i < 3 * w; ++i) {
    const int fi = m.free[3 * static_cast<std::size_t>(m.wall[static_cast<std::size_t>(i / 3)]) + static_cast<std::size_t>(i % 3)];
    if (fi < 0) continue;  // a held coordinate does not move
    for (int j = 0; j < 3 * w; ++j) {
      const int fj = m.free[3 * static_cast<std::size_t>(m.wall[static_cast<std::size_t>(j / 3)]) + static_cast<std::size_t>(j % 3)];
      if (fj >= 0) C(i, j) = Sinv(m.pos[static_cast<std::size_t>(fi)] - m.n_rest, m.pos[static_cast<std::size_t>(fj)] - m.n_rest);
    }
  }
  return 0.5 * (C + C.transpose());  // symmetric to the bit
}

Eigen::MatrixXd wall_compliance(const LinearProblem& p, const std::vector<std::int32_t>& wall) {
  // at rest the corotational tangent is Hooke's stiffness
  const Tangent t(p, Law::corotational, hooke_elements(p), p.mesh->x, wall);
  return t.ok() ? t.compliance() : Eigen::MatrixXd{};
}

void add_pressure(std::vector<double>& force, const std::vector<Vec3>& x,
                  const std::vector<std::array<std::int32_t, 3>>& triangles, double p) {
  for (const auto& t : triangles) {
    // half the cross product is the outward area vector: the pressure pushes against it
    const Vec3 f = -p * 0.5 * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]) / 3.0;
    for (std::int32_t i : t)
      for (int a = 0; a < 3; ++a) force[static_cast<std::size_t>(3 * i + a)] += f[a];
  }
}

std::vector<std::array<std::int32_t, 3>> boundary(const TetMesh& mesh) {
  // a face seen once is on the boundary; its orientation as the tetrahedron has it,
  // turned outward (the fourth corner behind it)
  std::map<std::array<std::int32_t, 3>, std::pair<int, std::array<std::int32_t, 3>>> seen;
  constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  for (const auto& t : mesh.tets)
    for (const auto& f : kFaces) {
      std::array<std::int32_t, 3> tri{t[static_cast<std::size_t>(f[0])], t[static_cast<std::size_t>(f[1])],
                                      t[static_cast<std::size_t>(f[2])]};
      std::array<std::int32_t, 3> key = tri;
      std::sort(key.begin(), key.end());
      auto [it, fresh] = seen.try_emplace(key, 0, tri);
      ++it->second.first;
    }
  std::vector<std::array<std::int32_t, 3>> out;
  for (const auto& [key, v] : seen)
    if (v.first == 1) out.push_back(v.second);
  return out;
}

}  // namespace keyhole::fem
