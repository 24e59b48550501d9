// A kind's parameters as data. Each kind (an estimator today) lists its keys with
// their type, unit, accepted range, default and one line of doc; the parser reads the
// kind's keys by that list, the resolved scene writes them back, and
// docs/scene-reference.md shows them (a test checks the rows against the lists). The
// values travel as numbers in the list's slots; the kind's own file turns them into
// its parameters.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <string_view>

#include "core/types.hpp"

namespace keyhole {

enum class ParamType {
  number,
  covariance,           // a symmetric, positive semidefinite 3x3 matrix
  covariance_definite,  // a symmetric, positive definite 3x3 matrix
};

struct ParamSpec {
  const char* key;
  ParamType type;
  const char* unit;   // as the docs write it; "–" for none
  double lo, hi;      // a number's accepted interval, lo < v (lo_open) or lo <= v, v <= hi
  bool lo_open;
  std::array<double, 9> def;  // the default: a number in def[0], a matrix row-major
  const char* doc;            // one line
};

// a number takes one slot, a matrix nine (row-major), in the list's order
constexpr int slot_count(ParamType t) { return t == ParamType::number ? 1 : 9; }
inline constexpr std::size_t kMaxParamSlots = 32;

// A kind's values, in its list's slots, and the list they were written for (kinds
// that share a list share their values).
struct ParamValues {
  std::array<double, kMaxParamSlots> v{};
  const ParamSpec* of = nullptr;
};

// The first slot of params[i].
int param_slot(std::span<const ParamSpec> params, std::size_t i);
// The index of `key` in params, or -1.
int param_index(std::span<const ParamSpec> params, std::string_view key);
// Every key at its default.
ParamValues param_defaults(std::span<const ParamSpec> params);
// The value of `key` (which the list must hold: std::invalid_argument otherwise).
double param_number(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
Mat3 param_matrix(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, double x);
void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, const Mat3& m);

}  // namespace keyhole
