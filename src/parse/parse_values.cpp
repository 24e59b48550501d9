// The scene reader: typed values (numbers, vectors, names, choices) and maps (unknown keys, their closest valid one).
#include "parse/parse_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string_view>

namespace keyhole::scene_detail {

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string join(const std::string& path, std::size_t index) {
  return join(path, std::to_string(index));
}

std::string items(std::size_t n) {
  return std::to_string(n) + (n == 1 ? " item" : " items");
}

// A number as YAML writes it. std::from_chars does the real work (no locale, whole
// string); YAML's own .inf/.nan spellings are accepted so that they are reported as
// "must be finite" rather than "not a number".
bool parse_number(const std::string& text, double& v) {
  std::string_view s = text;
  bool neg = false;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    neg = s[0] == '-';
    s.remove_prefix(1);
  }
  if (s == ".inf" || s == ".Inf" || s == ".INF") {
    v = neg ? -kInf : kInf;
    return true;
  }
  if (text == ".nan" || text == ".NaN" || text == ".NAN") {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s.empty() || s[0] == '+' || s[0] == '-') return false;  // "+-1", "--1"
  double x = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  v = neg ? -x : x;
  return true;
}

void Reader::error(const SourceLoc& loc, const std::string& path, const std::string& msg) {
  diags_.push_back(Diagnostic{loc, path, msg});
}

bool Reader::number(const SNode& n, const std::string& path, const Range& r, double& out) {
  double v = 0;
  if (n.is_scalar() && !n.plain) {
    error(n.loc, path, "expected a number, got the string " + describe(n) + " (quoted or tagged)");
    return false;
  }
  if (!n.is_scalar() || !parse_number(n.text, v)) {
    error(n.loc, path, "expected a number, got " + describe(n));
    return false;
  }
  if (!std::isfinite(v)) {
    error(n.loc, path, "must be finite (got " + n.text + ")");
    return false;
  }
  if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) {
    error(n.loc, path, std::string(r.lo_open ? "must be > " : "must be >= ") + shortest(r.lo) +
                           " (got " + clip(n.text) + ")");
    return false;
  }
  if (r.hi_open ? !(v < r.hi) : !(v <= r.hi)) {
    error(n.loc, path, std::string(r.hi_open ? "must be < " : "must be <= ") + shortest(r.hi) +
                           " (got " + clip(n.text) + ")");
    return false;
  }
  out = v;
  return true;
}

bool Reader::list_of(const SNode& n, const std::string& path, std::size_t count,
                     const std::string& what) {
  if (!n.is_sequence()) {
    error(n.loc, path, "expected " + what + ", got " + describe(n));
    return false;
  }
  if (n.items.size() != count) {
    error(n.loc, path, "expected " + what + ", got " + items(n.items.size()));
    return false;
  }
  return true;
}

bool Reader::numbers(const SNode& n, const std::string& path, std::size_t count, const Range& r,
                     double* out) {
  if (!list_of(n, path, count, "a list of " + std::to_string(count) + " numbers")) return false;
  bool ok = true;
  for (std::size_t i = 0; i < count; ++i) ok &= number(n.items[i], join(path, i), r, out[i]);
  return ok;
}

bool Reader::direction(const SNode& n, const std::string& path, const Vec3& v, Vec3& out) {
  const double big = v.cwiseAbs().maxCoeff();
  const double norm = big > 0.0 ? big * (v / big).norm() : 0.0;
  if (!(norm >= 1e-6 && norm <= 1e6)) {
    error(n.loc, path, "must be a non-zero direction, of length within [1e-6, 1e6] (got length " + shortest(norm) + ")");
    return false;
  }
  out = v / v.stableNorm();  // as before the range check: the same bits
  return true;
}

bool Reader::vec3(const SNode& n, const std::string& path, const Range& r, Vec3& out) {
  double v[3];
  if (!numbers(n, path, 3, r, v)) return false;
  out = Vec3(v[0], v[1], v[2]);
  return true;
}

bool Reader::mat3(const SNode& n, const std::string& path, Mat3& out) {
  const std::string what = "a 3x3 matrix (a list of 3 rows of 3 numbers)";
  if (!n.is_sequence()) {
    error(n.loc, path, "expected " + what + ", got " + describe(n));
    return false;
  }
  if (n.items.size() != 3) {
    error(n.loc, path, "expected " + what + ", got " + std::to_string(n.items.size()) +
                           (n.items.size() == 1 ? " row" : " rows"));
    return false;
  }
  bool ok = true;
  Mat3 m;
  for (std::size_t i = 0; i < 3; ++i) {
    const SNode& row = n.items[i];
    const std::string rpath = join(path, i);
    if (!row.is_sequence() || row.items.size() != 3) {
      error(row.loc, rpath,
            "expected " + what + ", got a row of " +
                (row.is_sequence() ? items(row.items.size()) : describe(row)));
      ok = false;
      continue;
    }
    for (std::size_t j = 0; j < 3; ++j)
      ok &= number(row.items[j], join(rpath, j), closed(-kMaxJacobianEntry, kMaxJacobianEntry), m(i, j));
  }
  if (ok) out = m;
  return ok;
}

int Reader::choice(const SNode& n, const std::string& path, std::initializer_list<const char*> names) {
  return choice(n, path, std::span<const char* const>(names.begin(), names.size()));
}

int Reader::choice(const SNode& n, const std::string& path, std::span<const char* const> names) {
  std::string list;
  int i = 0;
  for (const char* name : names) {
    if (n.is_scalar() && n.text == name) return i;
    list += (i++ ? ", " : "") + std::string(name);
  }
  const std::string close = n.is_scalar() ? closest_key(n.text, names) : "";
  error(n.loc, path, "expected one of " + list + ", got " + describe(n) +
                         (close.empty() ? "" : ": did you mean '" + close + "'?"));
  return -1;
}

bool Reader::name(const SNode& n, const std::string& path, bool allow_dot, std::string& out) {
  if (!n.is_scalar()) {
    error(n.loc, path, "expected a string, got " + describe(n));
    return false;
  }
  const char* pattern = allow_dot ? "[A-Za-z0-9_.-]+" : "[A-Za-z0-9_-]+";
  bool ok = !n.text.empty();
  for (char ch : n.text) {
    const bool alnum = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    if (!(alnum || ch == '_' || ch == '-' || (allow_dot && ch == '.'))) ok = false;
  }
  if (!ok) {
    error(n.loc, path, std::string("must match ") + pattern + " (got '" + clip(n.text) + "')");
    return false;
  }
  if (n.text == "." || n.text == "..") {  // would name the output folder's parent
    error(n.loc, path, "must not be '.' or '..'");
    return false;
  }
  if (n.text.size() > kMaxNameLength) {
    error(n.loc, path, "must be at most " + std::to_string(kMaxNameLength) + " characters (got " +
                           std::to_string(n.text.size()) + ")");
    return false;
  }
  out = n.text;
  return true;
}

void Reader::derived_name(const SNode& root, const std::string& stem, Scene& s) {
  SNode n;
  n.kind = SNode::Kind::scalar;
  n.text = stem;
  n.loc = root.loc;
  std::vector<Diagnostic> why;
  Reader(why, nullptr).name(n, "name", true, s.name);
  for (const Diagnostic& d : why)
    error(root.loc, "name", "the scene's name '" + stem + "', taken from the file name, " +
                                d.message.substr(0, d.message.find(" (got")) +
                                ": give the scene a `name:`");
}

bool Reader::uint64(const SNode& n, const std::string& path, std::uint64_t& out) {
  std::string_view s = n.is_scalar() ? std::string_view(n.text) : std::string_view();
  const bool neg = !s.empty() && s[0] == '-';
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.remove_prefix(1);
  const bool digits =
      !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!n.is_scalar() || !n.plain || !digits) {
    error(n.loc, path, "expected a non-negative integer, got " + describe(n));
    return false;
  }
  if (neg && s.find_first_not_of('0') != std::string_view::npos) {
    error(n.loc, path, "must be >= 0 (got " + n.text + ")");
    return false;
  }
  std::uint64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc()) {
    error(n.loc, path, "must be <= " + std::to_string(std::numeric_limits<std::uint64_t>::max()) +
                           " (got " + clip(n.text) + ")");
    return false;
  }
  out = v;
  return true;
}

bool Reader::open_map(const SNode& n, const std::string& path, std::initializer_list<const char*> keys) {
  return open_map(n, path, std::span<const char* const>(keys.begin(), keys.size()));
}

bool Reader::open_map(const SNode& n, const std::string& path, std::span<const char* const> keys) {
  if (!n.is_map()) {
    error(n.loc, path, "expected a map, got " + describe(n));
    return false;
  }
  for (const SEntry& e : n.entries) {
    bool known = false;
    for (const char* k : keys) known = known || e.key == k;
    if (known) continue;
    std::string hint;
    for (const char* k : keys) hint += (hint.empty() ? "" : ", ") + std::string(k);
    // past the first thousand errors nobody reads a guess: spare a hostile file's cost
    const std::string close = diags_.size() < 1000 ? closest_key(e.key, keys) : "";
    error(e.key_loc, join(path, e.key),
          "unknown key '" + clip(e.key) + "'" + (close.empty() ? "" : ": did you mean '" + close + "'?") +
              " (valid keys: " + hint + ")");
  }
  return true;
}

std::string Reader::closest_key(const std::string& typed, std::span<const char* const> keys) {
  const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
  const auto distance = [&](const std::string& a, const std::string& b) {
    // optimal string alignment, in half edits
    std::vector<std::vector<int>> d(a.size() + 1, std::vector<int>(b.size() + 1, 0));
    for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = static_cast<int>(2 * i);
    for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = static_cast<int>(2 * j);
    for (std::size_t i = 1; i <= a.size(); ++i)
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const int sub = a[i - 1] == b[j - 1] ? 0 : lower(a[i - 1]) == lower(b[j - 1]) ? 1 : 2;
        int v = std::min({d[i - 1][j] + 2, d[i][j - 1] + 2, d[i - 1][j - 1] + sub});
        if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) v = std::min(v, d[i - 2][j - 2] + 2);
        d[i][j] = v;
      }
    return d[a.size()][b.size()];
  };
  if (typed.size() > 64) return "";  // no key is that long; spare the table
  std::string best;
  int best_d = 1 << 30;
  bool tie = false;
  for (const char* k : keys) {
    const int dist = distance(typed, k);
    if (dist < best_d) {
      best_d = dist;
      best = k;
      tie = false;
    } else if (dist == best_d) {
      tie = true;
    }
  }
  const int limit = std::min(4, static_cast<int>(2 * best.size()) / 3);  // half edits
  if (tie || best_d > limit) return "";
  return best;
}

const SNode* Reader::require(const SNode& map, const std::string& path, const char* key) {
  const SNode* n = map.find(key);
  if (!n) error(map.loc, join(path, key), std::string("missing required key '") + key + "'");
  return n;
}

bool Reader::param_value(const SNode& n, const std::string& path, std::span<const ParamSpec> params,
                         std::size_t i, ParamValues& v, std::vector<ParamValues>* records,
                         std::vector<std::vector<double>>* lists) {
  const bool ok = read_param(n, path, params, i, v, records, lists);
  // a map's fields mark themselves (param_map of the fields)
  if (ok && params[i].type != ParamType::map) mark_written(v, params, params[i].key);
  return ok;
}

bool Reader::read_param(const SNode& n, const std::string& path, std::span<const ParamSpec> params,
                        std::size_t i, ParamValues& v, std::vector<ParamValues>* records,
                        std::vector<std::vector<double>>* lists) {
  const ParamSpec& p = params[i];
  const auto slot = static_cast<std::size_t>(param_slot(params, i));
  const Range range{p.lo, p.hi, p.lo_open, p.hi_open};
  switch (p.type) {
    case ParamType::number: return number(n, path, range, v.v[slot]);
    case ParamType::integer: {
      double k = 0;
      if (!number(n, path, range, k)) return false;
      if (k != std::floor(k)) {
        error(n.loc, path, "must be an integer (got " + n.text + ")");
        return false;
      }
      v.v[slot] = k;
      return true;
    }
    case ParamType::vec3: return numbers(n, path, 3, range, &v.v[slot]);
    case ParamType::matrix:
    case ParamType::covariance:
    case ParamType::covariance_definite: {
      Mat3 m;
      const bool ok = p.type == ParamType::matrix ? mat3(n, path, m)
                                                  : covariance(n, path, p.type == ParamType::covariance_definite, m);
      if (ok)
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) v.v[slot + static_cast<std::size_t>(3 * r + c)] = m(r, c);
      return ok;
    }
    case ParamType::choice: {
      const int k = choice(n, path, p.choice_list());
      if (k >= 0) v.v[slot] = k;
      return k >= 0;
    }
    case ParamType::number_list:
    case ParamType::vec3_list: {
      const bool points = p.type == ParamType::vec3_list;
      if (!n.is_sequence() || n.items.empty() || n.items.size() > p.max_items) {
        error(n.loc, path, "expected a list of 1 to " + std::to_string(p.max_items) + " " +
                               (points ? "points [x, y, z]" : std::string(p.key)) + " (" + p.unit + "), got " +
                               describe(n));
        return false;
      }
      std::vector<double> items;
      bool ok = true;
      for (std::size_t k = 0; k < n.items.size(); ++k) {
        if (points) {
          Vec3 x;
          if (vec3(n.items[k], join(path, k), range, x)) items.insert(items.end(), {x.x(), x.y(), x.z()});
          else ok = false;
          continue;
        }
        double x = 0;
        if (!number(n.items[k], join(path, k), range, x)) {
          ok = false;
          continue;
        }
        if (p.increasing && !items.empty() && !(x > items.back())) {
          error(n.items[k].loc, join(path, k), std::string(p.key) + " must increase (got " + n.items[k].text +
                                                   " after " + shortest(items.back()) + ")");
          ok = false;
        }
        items.push_back(x);
      }
      const int at = list_index(params, p.key);
      if (lists && at >= 0) {
        if (lists->size() <= static_cast<std::size_t>(at)) lists->resize(empty_lists(params).size());
        (*lists)[static_cast<std::size_t>(at)] = items;
      }
      return ok;
    }
    case ParamType::tet_mesh:
      // the file is read with the rest of the kind's map (Reader::tet_mesh)
      if (!n.is_scalar() || n.text.empty()) {
        error(n.loc, path, "expected the path of a tetrahedral mesh file (.msh), got " + describe(n));
        return false;
      }
      return true;
    case ParamType::records: {
      if (!n.is_sequence() || n.items.empty()) {
        error(n.loc, path, "expected a non-empty list of maps, got " + describe(n));
        return false;
      }
      const std::span<const ParamSpec> fields = p.field_list();
      std::vector<ParamValues> out;
      for (std::size_t k = 0; k < n.items.size(); ++k) {
        const std::vector<ParamValues>& from = *records;
        ParamValues r = k < from.size() ? from[k] : from.empty() ? param_defaults(fields) : from.back();
        r = values_for(r, fields);
        param_map(n.items[k], join(path, k), fields, r, nullptr);
        out.push_back(r);
      }
      *records = out;
      return true;
    }
    case ParamType::map: {
      if (!n.is_map()) {
        error(n.loc, path, "expected a map, got " + describe(n));
        return false;
      }
      // the fields read as a list of their own, in the map's slots
      const std::span<const ParamSpec> fields = p.field_list();
      const int count = param_slots(p);
      ParamValues inner = param_defaults(fields);
      for (int k = 0; k < count; ++k) {
        inner.v[static_cast<std::size_t>(k)] = v.v[slot + static_cast<std::size_t>(k)];
        if (v.written & (std::uint32_t{1} << (slot + static_cast<std::size_t>(k)))) inner.written |= std::uint32_t{1} << k;
      }
      param_map(n, path, fields, inner, nullptr);
      for (int k = 0; k < count; ++k) {
        v.v[slot + static_cast<std::size_t>(k)] = inner.v[static_cast<std::size_t>(k)];
        if (inner.written & (std::uint32_t{1} << k)) v.written |= std::uint32_t{1} << (slot + static_cast<std::size_t>(k));
      }
      return true;
    }
  }
  return false;
}

void Reader::param_map(const SNode& n, const std::string& path, std::span<const ParamSpec> params, ParamValues& v,
                       std::vector<ParamValues>* records, std::vector<std::vector<double>>* lists) {
  std::vector<const char*> keys;
  for (const ParamSpec& p : params) keys.push_back(p.key);
  if (!open_map(n, path, keys)) return;
  v = values_for(v, params);
  std::vector<char> ok(params.size(), 1);
  for (const SEntry& en : n.entries) {
    const int i = param_index(params, en.key);
    if (i < 0) continue;  // reported by open_map
    ok[static_cast<std::size_t>(i)] =
        param_value(en.value, join(path, en.key), params, static_cast<std::size_t>(i), v, records, lists);
  }
  // a key that may not be below another: written alone, the other raises it
  for (std::size_t i = 0; i < params.size(); ++i) {
    const ParamSpec& p = params[i];
    if (!p.at_least) continue;
    const int j = param_index(params, p.at_least);
    const SNode* mine = n.find(p.key);
    const SNode* other = n.find(p.at_least);
    if (!ok[i] || !ok[static_cast<std::size_t>(j)] || (!mine && !other)) continue;
    double& x = v.v[static_cast<std::size_t>(param_slot(params, i))];
    const double y = v.v[static_cast<std::size_t>(param_slot(params, static_cast<std::size_t>(j)))];
    if (!mine) x = std::max(x, y);
    if (x < y)
      error((mine ? mine : other)->loc, join(path, mine ? p.key : p.at_least),
            std::string(p.key) + " = " + shortest(x) + " must be >= " + p.at_least + " = " + shortest(y));
  }
}

}  // namespace keyhole::scene_detail
