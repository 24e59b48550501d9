#include "core/schema.hpp"

#include <stdexcept>
#include <string>

namespace keyhole {

int param_slots(const ParamSpec& p) {
  if (p.type != ParamType::map) return slot_count(p.type);
  int n = 0;
  for (const ParamSpec& f : p.field_list()) n += param_slots(f);
  return n;
}

int param_slot(std::span<const ParamSpec> params, std::size_t i) {
  int slot = 0;
  for (std::size_t k = 0; k < i; ++k) slot += param_slots(params[k]);
  return slot;
}

const ParamSpec* param_find(std::span<const ParamSpec> params, std::string_view key, int& slot) {
  const std::size_t dot = key.find('.');
  const int i = param_index(params, key.substr(0, dot));
  if (i < 0) return nullptr;
  const ParamSpec& p = params[static_cast<std::size_t>(i)];
  slot = param_slot(params, static_cast<std::size_t>(i));
  if (dot == std::string_view::npos) return &p;
  if (p.type != ParamType::map) return nullptr;
  int inner = 0;
  const ParamSpec* f = param_find(p.field_list(), key.substr(dot + 1), inner);
  slot += inner;
  return f;
}

namespace {
std::uint32_t slot_bits(int slot, int count) {
  std::uint32_t b = 0;
  for (int k = 0; k < count; ++k) b |= std::uint32_t{1} << (slot + k);
  return b;
}
}  // namespace

bool param_written(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key) {
  int slot = 0;
  const ParamSpec* p = param_find(params, key, slot);
  if (!p) throw std::invalid_argument("no parameter '" + std::string(key) + "'");
  return (v.written & slot_bits(slot, param_slots(*p))) != 0;
}

void mark_written(ParamValues& v, std::span<const ParamSpec> params, std::string_view key) {
  int slot = 0;
  const ParamSpec* p = param_find(params, key, slot);
  if (!p) throw std::invalid_argument("no parameter '" + std::string(key) + "'");
  v.written |= slot_bits(slot, param_slots(*p));
}

int param_index(std::span<const ParamSpec> params, std::string_view key) {
  for (std::size_t i = 0; i < params.size(); ++i)
    if (key == params[i].key) return static_cast<int>(i);
  return -1;
}

namespace {
void fill_defaults(std::span<const ParamSpec> params, double* out) {
  for (std::size_t i = 0; i < params.size(); ++i) {
    const int s = param_slot(params, i);
    if (params[i].type == ParamType::map) {
      fill_defaults(params[i].field_list(), out + s);
      continue;
    }
    for (int k = 0; k < slot_count(params[i].type); ++k) out[s + k] = params[i].def[static_cast<std::size_t>(k)];
  }
}
}  // namespace

ParamValues param_defaults(std::span<const ParamSpec> params) {
  ParamValues v;
  v.of = params.data();
  fill_defaults(params, v.v.data());
  return v;
}

namespace {
// the first slot of `key`, which must hold `slots` numbers
int checked(std::span<const ParamSpec> params, std::string_view key, int slots) {
  int slot = 0;
  const ParamSpec* p = param_find(params, key, slot);
  if (!p) throw std::invalid_argument("no parameter '" + std::string(key) + "'");
  const int has = p->type == ParamType::map ? -1 : slot_count(p->type);
  if (has != slots)
    throw std::invalid_argument("parameter '" + std::string(key) + "' holds " + std::to_string(has) +
                                " numbers, not " + std::to_string(slots));
  return slot;
}
}  // namespace

double param_number(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key) {
  return v.v[static_cast<std::size_t>(checked(params, key, 1))];
}

Mat3 param_matrix(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key) {
  const auto s = static_cast<std::size_t>(checked(params, key, 9));
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = v.v[s + static_cast<std::size_t>(3 * r + c)];
  return m;
}

void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, double x) {
  v.v[static_cast<std::size_t>(checked(params, key, 1))] = x;
}

void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, const Mat3& m) {
  const auto s = static_cast<std::size_t>(checked(params, key, 9));
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v.v[s + static_cast<std::size_t>(3 * r + c)] = m(r, c);
}

Vec3 param_vec3(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key) {
  const auto s = static_cast<std::size_t>(checked(params, key, 3));
  return Vec3(v.v[s], v.v[s + 1], v.v[s + 2]);
}

void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, const Vec3& x) {
  const auto s = static_cast<std::size_t>(checked(params, key, 3));
  for (std::size_t k = 0; k < 3; ++k) v.v[s + k] = x[static_cast<int>(k)];
}

int list_index(std::span<const ParamSpec> params, std::string_view key) {
  int n = 0;
  for (const ParamSpec& p : params) {
    const bool list = p.type == ParamType::number_list || p.type == ParamType::vec3_list;
    if (key == p.key) return list ? n : -1;
    n += list;
  }
  return -1;
}

std::vector<std::vector<double>> empty_lists(std::span<const ParamSpec> params) {
  std::size_t n = 0;
  for (const ParamSpec& p : params) n += p.type == ParamType::number_list || p.type == ParamType::vec3_list;
  return std::vector<std::vector<double>>(n);
}

ParamValues values_for(const ParamValues& v, std::span<const ParamSpec> params) {
  return v.of == params.data() ? v : param_defaults(params);
}

}  // namespace keyhole
