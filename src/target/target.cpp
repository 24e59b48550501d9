// The target kinds' table and their keys by name; a tissue target's tie to the nodes.
#include "target/target.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "target/kinds.hpp"

namespace keyhole::target {

const Kind& kind_of(TargetType type) {
  switch (type) {
#define KEYHOLE_TARGET(id, name, kind) \
  case TargetType::id: return detail::kind();
#include "scene/targets.def"
#undef KEYHOLE_TARGET
  }
  return detail::static_kind();
}

TargetConfig config(TargetType type) {
  TargetConfig g;
  g.type = type;
  g.values = param_defaults(kind_of(type).params());
  g.lists = empty_lists(kind_of(type).params());
  return g;
}

ParamValues values_of(const TargetConfig& g) { return values_for(g.values, kind_of(g.type).params()); }

double number(const TargetConfig& g, std::string_view key) {
  return param_number(values_of(g), kind_of(g.type).params(), key);
}
Vec3 vec3(const TargetConfig& g, std::string_view key) { return param_vec3(values_of(g), kind_of(g.type).params(), key); }
void set(TargetConfig& g, std::string_view key, double v) {
  g.values = values_of(g);
  set_param(g.values, kind_of(g.type).params(), key, v);
}
void set(TargetConfig& g, std::string_view key, const Vec3& v) {
  g.values = values_of(g);
  set_param(g.values, kind_of(g.type).params(), key, v);
}

namespace {
std::size_t list_at(const TargetConfig& g, std::string_view key) {
  const int i = list_index(kind_of(g.type).params(), key);
  if (i < 0) throw std::invalid_argument("no list '" + std::string(key) + "' in a " + to_string(g.type) + " target");
  return static_cast<std::size_t>(i);
}
const std::vector<double> kNone;
}  // namespace

const std::vector<double>& list(const TargetConfig& g, std::string_view key) {
  const std::size_t i = list_at(g, key);
  return i < g.lists.size() ? g.lists[i] : kNone;
}
std::vector<Vec3> points(const TargetConfig& g, std::string_view key) {
  const std::vector<double>& v = list(g, key);
  std::vector<Vec3> p;
  for (std::size_t k = 0; k + 2 < v.size(); k += 3) p.emplace_back(v[k], v[k + 1], v[k + 2]);
  return p;
}
void set_list(TargetConfig& g, std::string_view key, const std::vector<double>& items) {
  const std::size_t i = list_at(g, key);
  if (g.lists.size() <= i) g.lists.resize(empty_lists(kind_of(g.type).params()).size());
  g.lists[i] = items;
}
void set_points(TargetConfig& g, std::string_view key, const std::vector<Vec3>& items) {
  std::vector<double> v;
  for (const Vec3& p : items) v.insert(v.end(), {p.x(), p.y(), p.z()});
  set_list(g, key, v);
}

TissuePoint::TissuePoint(std::span<const Vec3> x, std::span<const int> nodes, std::span<const double> weights) {
  n_ = static_cast<int>(std::min({nodes.size(), weights.size(), static_cast<std::size_t>(kMaxNodes)}));
  for (int i = 0; i < n_; ++i) {
    const auto u = static_cast<std::size_t>(i);
    index_[u] = nodes[u];
    weight_[u] = weights[u];
    x0_[u] = x[static_cast<std::size_t>(nodes[u])];
  }
}

TissuePoint::TissuePoint(std::span<const Vec3> x, const Vec3& p, int k) {
  // the k nearest nodes, by a partial selection (k is small), ties to the lower index
  n_ = std::clamp(k, 0, std::min<int>(kMaxNodes, static_cast<int>(x.size())));
  std::array<double, kMaxNodes> d{};
  for (int i = 0; i < n_; ++i) d[static_cast<std::size_t>(i)] = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < x.size(); ++j) {
    const double dj = (x[j] - p).norm();
    int at = n_;
    while (at > 0 && dj < d[static_cast<std::size_t>(at - 1)]) --at;
    if (at == n_) continue;
    for (int i = n_ - 1; i > at; --i) {
      d[static_cast<std::size_t>(i)] = d[static_cast<std::size_t>(i - 1)];
      index_[static_cast<std::size_t>(i)] = index_[static_cast<std::size_t>(i - 1)];
    }
    d[static_cast<std::size_t>(at)] = dj;
    index_[static_cast<std::size_t>(at)] = static_cast<int>(j);
  }
  // inverse-distance weights (Shepard's): a point on a node follows that node alone
  double sum = 0.0;
  for (int i = 0; i < n_; ++i) {
    const auto u = static_cast<std::size_t>(i);
    x0_[u] = x[static_cast<std::size_t>(index_[u])];
    weight_[u] = d[0] < 1e-12 ? (i == 0 ? 1.0 : 0.0) : 1.0 / d[u];
    sum += weight_[u];
  }
  for (int i = 0; i < n_; ++i) weight_[static_cast<std::size_t>(i)] /= sum;
}

Vec3 TissuePoint::displacement(std::span<const Vec3> x) const {
  Vec3 u = Vec3::Zero();
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    u += weight_[k] * (x[static_cast<std::size_t>(index_[k])] - x0_[k]);
  }
  return u;
}

}  // namespace keyhole::target
