// A kind's parameters as data. Each kind (an estimator today) lists its keys with
// their type, unit, accepted range, default and one line of doc; the parser reads the
// kind's keys by that list, the resolved scene writes them back, and
// docs/scene-reference.md shows them (a test checks the rows against the lists). The
// values travel as numbers in the list's slots; the kind's own file turns them into
// its parameters.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/types.hpp"

namespace keyhole {

enum class ParamType {
  number,
  integer,              // a whole number
  vec3,                 // three numbers, each in the range
  matrix,               // a 3x3 matrix, each entry in the range
  covariance,           // a symmetric, positive semidefinite 3x3 matrix
  covariance_definite,  // a symmetric, positive definite 3x3 matrix
  records,              // a non-empty list of maps, each with the keys `fields` lists
  choice,               // one of `choices` (its value: the index)
  number_list,          // a non-empty list of numbers, each in the range
  vec3_list,            // a non-empty list of 3-number lists, each coordinate in the range
  tet_mesh,             // a path to a tetrahedral mesh file (Gmsh's .msh), relative to the
                        // scene; read with the scene (the kind's config holds it, not a slot)
  map,                  // one map with the keys `fields` lists, its values in the list's own
                        // slots (the fields' in order); its keys are named `key.field`
};

struct ParamSpec;

struct ParamSpec {
  const char* key;
  ParamType type;
  const char* unit;   // as the docs write it; "–" for none
  double lo, hi;      // a number's accepted interval, lo < v (lo_open) or lo <= v, v <= hi
  bool lo_open;
  std::array<double, 9> def;  // the default: a number in def[0], a matrix row-major
  const char* doc;            // one line
  // a further condition the reader checks (the reference's range column adds it)
  const char* note = nullptr;
  // records: each map's keys (their values sit in a list of their own, one per map)
  const ParamSpec* fields = nullptr;
  std::size_t field_count = 0;
  // a key of the same list this one may not be below: written alone, that key raises
  // this one to it (static friction follows kinetic friction)
  const char* at_least = nullptr;
  // choice: the names written (the default's index in def[0])
  const char* const* choices = nullptr;
  std::size_t choice_count = 0;
  // lists: at most this many items; a number list's items increasing
  std::size_t max_items = 10000;
  bool increasing = false;
  // no default: the kind needs it written (the kind's check says so)
  bool required = false;
  // a number's interval closed at hi unless this is set (v < hi)
  bool hi_open = false;
  // the default in words, where it is not a value (the reference writes it)
  const char* default_doc = nullptr;
  std::span<const ParamSpec> field_list() const { return {fields, field_count}; }
  std::span<const char* const> choice_list() const { return {choices, choice_count}; }
};

// a number (or a choice) takes one slot, a vector three, a matrix nine (row-major), in
// the list's order; records and lists take none (their items are lists of their own);
// a map its fields' (param_slots)
constexpr int slot_count(ParamType t) {
  switch (t) {
    case ParamType::number:
    case ParamType::integer:
    case ParamType::choice: return 1;
    case ParamType::vec3: return 3;
    case ParamType::records:
    case ParamType::number_list:
    case ParamType::vec3_list:
    case ParamType::tet_mesh:
    case ParamType::map: return 0;
    default: return 9;
  }
}
// the slots key p takes: slot_count of its type, or for a map the sum of its fields'
int param_slots(const ParamSpec& p);
inline constexpr std::size_t kMaxParamSlots = 32;

// A kind's values, in its list's slots, and the list they were written for (kinds
// that share a list share their values).
struct ParamValues {
  std::array<double, kMaxParamSlots> v{};
  const ParamSpec* of = nullptr;
  // bit s: slot s was written by the scene (the parser sets it; a kind's checks read it
  // through param_written, for keys that are required together or only with others)
  std::uint32_t written = 0;
};
static_assert(kMaxParamSlots <= 32, "ParamValues::written holds a bit per slot");

// The first slot of params[i].
int param_slot(std::span<const ParamSpec> params, std::size_t i);
// The index of `key` in params, or -1.
int param_index(std::span<const ParamSpec> params, std::string_view key);
// A key's spec and first slot, a map's field named `map.field` (nullptr: no such key).
const ParamSpec* param_find(std::span<const ParamSpec> params, std::string_view key, int& slot);
// Whether the scene wrote `key` (`map.field` for a map's; a map: any of its fields).
bool param_written(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
// Marks `key`'s slots written (the parser).
void mark_written(ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
// Every key at its default.
ParamValues param_defaults(std::span<const ParamSpec> params);
// The value of `key` (which the list must hold: std::invalid_argument otherwise).
double param_number(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
Mat3 param_matrix(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
Vec3 param_vec3(const ParamValues& v, std::span<const ParamSpec> params, std::string_view key);
void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, double x);
void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, const Mat3& m);
void set_param(ParamValues& v, std::span<const ParamSpec> params, std::string_view key, const Vec3& x);
// Where list key `key`'s items sit among a kind's lists (one per number_list or
// vec3_list key, in the table's order), or -1.
int list_index(std::span<const ParamSpec> params, std::string_view key);
// Every list key empty: a kind's lists before anything is written.
std::vector<std::vector<double>> empty_lists(std::span<const ParamSpec> params);

// The values `v` holds for `params`: v itself when written for that list, else its
// defaults (values of another kind, or none).
ParamValues values_for(const ParamValues& v, std::span<const ParamSpec> params);

// A condition across keys that a kind checks once a scene is read: reported at the
// first of `paths` that the scene writes (none written: the last, at the scene's
// start), each a full key path (orifice.network.friction_stiffness).
struct KeyProblem {
  std::vector<std::string> paths;
  std::string message;
  std::string report_as;  // the key path named (empty: the one the location came from)
};

}  // namespace keyhole
