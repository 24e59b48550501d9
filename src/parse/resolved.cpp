// The resolved scene (scene.resolved.yaml): every key of a validated Scene written
// out, defaults included, so that reading it back gives the same Scene and a run of
// it the same outputs. Numbers are written in their shortest round-trip form, which
// the parser reads back to the same double.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <numbers>
#include <string>

#include <yaml-cpp/yaml.h>

#include "parse/parse.hpp"

#include "control/estimator.hpp"
#include "orifice/orifice.hpp"
#include "sensor/sensor.hpp"
#include "target/target.hpp"
#include "core/text.hpp"

namespace keyhole {
namespace {

// a vector or matrix with its numbers as `f` writes them (shortest: the resolved scene's)
std::string vec(const Vec3& v, std::string (*f)(double) = shortest) {
  return "[" + f(v[0]) + ", " + f(v[1]) + ", " + f(v[2]) + "]";
}

template <std::size_t N>
std::string list(const std::array<double, N>& a) {
  std::string s = "[";
  for (std::size_t i = 0; i < N; ++i) s += (i ? ", " : "") + shortest(a[i]);
  return s + "]";
}

std::string mat(const Mat3& m, std::string (*f)(double) = shortest) {
  std::string s = "[";
  for (int i = 0; i < 3; ++i) s += (i ? ", " : "") + vec(m.row(i).transpose(), f);
  return s + "]";
}

// a string as a YAML scalar, quoted so that no name reads back as a number or null
std::string str(const std::string& v) {
  YAML::Emitter e;
  e << YAML::DoubleQuoted << v;
  return e.c_str();
}

class Out {
 public:
  void key(int depth, const std::string& k, const std::string& v = "") {
    text_.append(static_cast<std::size_t>(2 * depth), ' ');
    text_ += k + ":";
    if (!v.empty()) text_ += " " + v;
    text_ += "\n";
  }
  // a list item's first key ("- k: v") at `depth`
  void item(int depth, const std::string& k, const std::string& v) {
    text_.append(static_cast<std::size_t>(2 * depth), ' ');
    text_ += "- " + k + ": " + v + "\n";
  }
  std::string& text() { return text_; }

 private:
  std::string text_;
};

// a mesh path as it resolves from anywhere: absolute; empty for a built-in one
std::string mesh(const std::string& path, const std::string& builtin) {
  if (path.empty() || path == builtin) return "";
  return str(std::filesystem::absolute(path).lexically_normal().string());
}

// one key's value, as its type writes it
std::string value_text(std::span<const ParamSpec> params, std::size_t i, const ParamValues& v,
                       std::string (*f)(double) = shortest) {
  const auto s = static_cast<std::size_t>(param_slot(params, i));
  switch (params[i].type) {
    case ParamType::number: return f(v.v[s]);
    case ParamType::integer: return std::to_string(static_cast<long long>(v.v[s]));
    case ParamType::vec3: return vec(Vec3(v.v[s], v.v[s + 1], v.v[s + 2]), f);
    case ParamType::choice: return params[i].choices[static_cast<std::size_t>(v.v[s])];
    case ParamType::records:
    case ParamType::number_list:
    case ParamType::vec3_list:
    case ParamType::tet_mesh:
    case ParamType::map: return "";
    default: return mat(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(&v.v[s]), f);
  }
}

// a kind's keys in its list's order; its list of maps as block items
// a kind's list as the resolved scene writes it: [1, 2], [[0, 0, 0], [1, 0, 0]]
std::string list_text(const ParamSpec& p, const std::vector<double>& items, std::string (*f)(double) = shortest) {
  std::string t = "[";
  const std::size_t step = p.type == ParamType::vec3_list ? 3 : 1;
  for (std::size_t k = 0; k + step <= items.size(); k += step) {
    t += k ? ", " : "";
    t += step == 3 ? vec(Vec3(items[k], items[k + 1], items[k + 2]), f) : f(items[k]);
  }
  return t + "]";
}

void kind_keys(Out& o, int d, std::span<const ParamSpec> params, const ParamValues& v,
               const std::vector<ParamValues>& records, const std::vector<std::vector<double>>* lists = nullptr,
               const std::function<bool(const char*)>& used = nullptr, const std::string* mesh_file = nullptr) {
  for (std::size_t i = 0; i < params.size(); ++i) {
    const ParamSpec& p = params[i];
    if (used && !used(p.key)) continue;
    if (p.type == ParamType::tet_mesh) {
      // absolute, so the resolved scene reads it from anywhere
      if (mesh_file && !mesh_file->empty()) o.key(d, p.key, mesh(*mesh_file, ""));
      continue;
    }
    if (p.type == ParamType::number_list || p.type == ParamType::vec3_list) {
      const int at = list_index(params, p.key);
      static const std::vector<double> none;
      const std::vector<double>& items =
          lists && at >= 0 && static_cast<std::size_t>(at) < lists->size() ? (*lists)[static_cast<std::size_t>(at)] : none;
      o.key(d, p.key, list_text(p, items));
      continue;
    }
    if (p.type == ParamType::map) {
      // its fields, named map.field to the filter, in the map's slots
      const std::span<const ParamSpec> fields = p.field_list();
      ParamValues inner = param_defaults(fields);
      const int at = param_slot(params, i);
      for (int k = 0; k < param_slots(p); ++k)
        inner.v[static_cast<std::size_t>(k)] = v.v[static_cast<std::size_t>(at + k)];
      o.key(d, p.key);
      for (std::size_t k = 0; k < fields.size(); ++k)
        if (!used || used((std::string(p.key) + "." + fields[k].key).c_str()))
          o.key(d + 1, fields[k].key, value_text(fields, k, inner));
      continue;
    }
    if (p.type != ParamType::records) {
      o.key(d, p.key, value_text(params, i, v));
      continue;
    }
    if (records.empty()) continue;
    o.key(d, p.key);
    const std::span<const ParamSpec> fields = p.field_list();
    for (const ParamValues& r : records) {
      const ParamValues rv = values_for(r, fields);
      for (std::size_t k = 0; k < fields.size(); ++k) {
        if (k == 0) o.item(d + 1, fields[k].key, value_text(fields, k, rv));
        else o.key(d + 2, fields[k].key, value_text(fields, k, rv));
      }
    }
  }
}

void controller(Out& o, int d, const ControllerConfig& c) {
  o.key(d, "type", to_string(c.type));
  o.key(d, "kp", shortest(c.kp));
  o.key(d, "ki", shortest(c.ki));
  o.key(d, "kd", shortest(c.kd));
  o.key(d, "J_hat0", mat(c.J_hat0));
  o.key(d, "broyden");
  o.key(d + 1, "alpha", shortest(c.broyden.alpha));
  o.key(d + 1, "r_eps", shortest(c.broyden.r_eps));
  o.key(d + 1, "increment", to_string(c.broyden.increment));
  if (!c.anti_windup) o.key(d, "anti_windup", "false");  // the default (true) stays implicit
  // the wrist law estimates nothing: the parser refuses an estimator there
  if (c.type == ControllerType::wrist) return;
  const EstimatorConfig& e = c.estimator;
  o.key(d, "estimator");
  o.key(d + 1, "type", to_string(e.type));
  const auto params = control::estimator_kind(e.type).params;
  const ParamValues v = control::estimator_values(e);
  for (const ParamSpec& p : params)
    o.key(d + 1, p.key, p.type == ParamType::number ? shortest(param_number(v, params, p.key)) : mat(param_matrix(v, params, p.key)));
}

// each key the parser reads for this type (it refuses the others)
void target_keys(Out& o, int d, const TargetConfig& g) {
  o.key(d, "type", to_string(g.type));
  o.key(d, "feed_forward", g.feed_forward ? "true" : "false");
  kind_keys(o, d, target::kind_of(g.type).params(), target::values_of(g), {}, &g.lists);
}

bool moving(const TargetConfig& g) { return g.type != TargetType::static_target || g.feed_forward; }

void sensor_keys(Out& o, int d, const SensorConfig& c) {
  const sensor::Kind& k = sensor::kind_of(c.type);
  o.key(d, "type", to_string(c.type));
  kind_keys(o, d, k.params(), sensor::values_of(c), {}, nullptr, [&](const char* key) { return k.writes(c, key); });
}

}  // namespace

std::string resolved_yaml(const Scene& s, const MeshCheck* builtins) {
  Out o;
  if (s.sweep.enabled) {
    // the base as written (each variant's folder holds its scene with every default)
    // and the grid written out as its variants, in order: the same variants, the
    // same folders
    o.text() = "# The scene after overrides, its sweep written out as variants: `keyhole run`\n"
               "# of this file gives the same outputs. Each variants/*/scene.resolved.yaml is\n"
               "# that variant's whole scene, every default written out.\n" + s.sweep.base_yaml;
    o.key(0, "sweep");
    o.key(1, "metric", s.sweep.metric);
    o.key(1, "variants");
    for (const SweepVariant& v : s.sweep.variants) {
      std::string m = "{";
      for (std::size_t i = 0; i < v.values.size(); ++i)
        m += (i ? ", " : "") + v.values[i].first + ": " + v.values[i].second;
      o.text() += "    - " + m + "}\n";
    }
    return o.text();
  }
  o.text() = "# The whole scene after defaults and overrides: `keyhole run` of this file\n"
             "# gives the same outputs.\n";
  o.key(0, "name", str(s.name));
  o.key(0, "seed", std::to_string(s.seed));
  o.key(0, "time");
  o.key(1, "duration", shortest(s.duration));
  o.key(1, "dt", shortest(s.dt));
  o.key(1, "settle");
  o.key(2, "max", shortest(s.settle));
  o.key(2, "tip_speed", shortest(s.settle_rest.tip_speed));
  o.key(2, "network_rate", shortest(s.settle_rest.network_rate));
  o.key(2, "hold", shortest(s.settle_rest.hold));

  const RobotConfig& r = s.robot;
  o.key(0, "robot");
  o.key(1, "q0", list(r.q0));
  o.key(1, "joint_damping", list(r.joint_damping));
  o.key(1, "q_min", list(r.q_min));
  o.key(1, "q_max", list(r.q_max));
  o.key(1, "gravity_compensation", shortest(r.gravity_compensation));
  o.key(1, "gravity", vec(r.gravity));
  o.key(1, "wrist", to_string(r.wrist));
  if (r.limited()) {  // off by default: absent, so older resolved scenes read the same
    o.key(1, "torque_limit", list(r.torque_limit));
    o.key(1, "speed_limit", list(r.speed_limit));
  }
  o.key(1, "links");
  for (const LinkParams& l : r.links) {
    o.item(2, "mass", shortest(l.mass));
    o.key(3, "com", vec(l.com));
    o.key(3, "inertia", vec(l.inertia));
  }

  const InstrumentConfig& ins = s.instrument;
  o.key(0, "instrument");
  o.key(1, "length", shortest(ins.length));
  o.key(1, "axis", vec(ins.axis));
  o.key(1, "mass", shortest(ins.mass));
  o.key(1, "com_distance", shortest(ins.com_distance));
  o.key(1, "inertia", vec(ins.inertia));
  o.key(1, "radius", shortest(ins.radius));

  const OrificeConfig& of = s.orifice;
  o.key(0, "orifice");
  o.key(1, "type", to_string(of.type));
  o.key(1, "point", vec(of.point));
  o.key(1, "axis", vec(of.axis));
  const orifice::Kind& ok = orifice::kind_of(of.type);
  if (*ok.block()) o.key(1, ok.block());
  kind_keys(o, *ok.block() ? 2 : 1, ok.params(), orifice::values_of(of), of.records, &of.lists,
            [&](const char* key) { return ok.uses(of, key); }, &of.mesh_file);

  o.key(0, "controller");
  controller(o, 1, s.controller);

  o.key(0, "metrics");
  o.key(1, "tolerance", shortest(s.metrics.tolerance));
  o.key(1, "force_limit", shortest(s.metrics.force_limit));
  if (s.metrics.divergence) o.key(1, "divergence", shortest(*s.metrics.divergence));

  if (s.sensors.any()) {
    o.key(0, "sensors");
    for (sensor::Role r : sensor::kRoles) {
      const SensorConfig& c = sensor::of(s.sensors, r);
      if (!c.enabled) continue;
      o.key(1, sensor::to_string(r));
      sensor_keys(o, 2, c);
    }
  }
  if (moving(s.target)) {
    o.key(0, "target");
    target_keys(o, 1, s.target);
  }

  o.key(0, "output");
  o.key(1, "log_dt", shortest(s.log_dt));
  if (s.probe_dt > 0.0) o.key(1, "probe_dt", shortest(s.probe_dt));
  o.key(1, "probe_hold", shortest(s.probe_hold));

  if (s.render.enabled) {
    const RenderConfig& rc = s.render;
    o.key(0, "render");
    std::string times = "[";
    for (std::size_t i = 0; i < rc.times.size(); ++i) times += (i ? ", " : "") + shortest(rc.times[i]);
    if (!rc.times.empty() || !rc.video) o.key(1, "times", times + "]");
    o.key(1, "width", std::to_string(rc.width));
    o.key(1, "height", std::to_string(rc.height));
    if (rc.video) {
      o.key(1, "video");
      o.key(2, "fps", shortest(rc.video->fps));
      o.key(2, "speed", shortest(rc.video->speed));
      o.key(2, "width", std::to_string(rc.video->width));
      o.key(2, "height", std::to_string(rc.video->height));
      o.key(2, "format", to_string(rc.video->format));
    }
    if (rc.camera) {
      o.key(1, "camera");
      o.key(2, "position", vec(rc.camera->position));
      o.key(2, "look_at", vec(rc.camera->look_at));
      o.key(2, "fov", shortest(rc.camera->fov_deg));
    }
    // the scene's own meshes, absolute; built-in ones stay built-in
    std::array<std::string, 6> links;
    bool any_link = false;
    for (std::size_t i = 0; i < 6; ++i) {
      links[i] = mesh(rc.link_meshes[i], builtins ? builtins->builtin_link(static_cast<int>(i) + 1) : "");
      any_link = any_link || !links[i].empty();
    }
    const std::string instrument = mesh(rc.instrument_mesh, builtins ? builtins->builtin_instrument() : "");
    const std::string orif = mesh(rc.orifice_mesh, builtins ? builtins->builtin_orifice(of.type) : "");
    if (any_link || !instrument.empty() || !orif.empty()) {
      o.key(1, "meshes");
      if (any_link) {
        o.key(2, "links");
        // a built-in link between the scene's own: its absolute path
        for (std::size_t i = 0; i < 6; ++i)
          o.text() += "      - " +
                      (links[i].empty() ? str(std::filesystem::absolute(rc.link_meshes[i]).string()) : links[i]) +
                      "\n";
      }
      if (!instrument.empty()) o.key(2, "instrument", instrument);
      if (!orif.empty()) o.key(2, "orifice", orif);
    }
  }

  o.key(0, "plots");
  std::string formats = "[";
  for (std::size_t i = 0; i < s.plots.formats.size(); ++i) formats += (i ? ", " : "") + s.plots.formats[i];
  o.key(1, "formats", formats + "]");

  if (s.campaign.enabled) {
    const CampaignConfig& c = s.campaign;
    o.key(0, "campaign");
    o.key(1, "trials_per_controller", std::to_string(c.trials_per_controller));
    std::string ctrls = "[";
    for (std::size_t i = 0; i < c.controllers.size(); ++i) ctrls += (i ? ", " : "") + std::string(to_string(c.controllers[i]));
    o.key(1, "controllers", ctrls + "]");
    o.key(1, "distance", shortest(c.distance));
    o.key(1, "start_box", vec(c.start_box));
  }

  // the trials written in the scene; a campaign's are generated again from the seed
  bool any = false;
  for (const TrialConfig& t : s.trials) {
    if (t.campaign) continue;
    if (!any) o.key(0, "trials");
    any = true;
    o.item(1, "name", str(t.name));
    o.key(2, "delta_T", vec(t.delta_T));
    o.key(2, "mode", to_string(t.mode));
    o.key(2, "start_offset", vec(t.start_offset));
    o.key(2, "controller");
    controller(o, 3, t.controller);
    if (moving(t.target) || moving(s.target)) {
      o.key(2, "target");
      target_keys(o, 3, t.target);
    }
  }
  return o.text();
}

namespace {
// a range's end as the reference writes it: 1000, 1e4, 1e20, 5e-4, 0.05
std::string bound(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e4) return std::to_string(static_cast<long long>(v));
  if (v == std::numbers::pi / 2) return "π/2";
  const int e = static_cast<int>(std::lround(std::log10(std::abs(v))));
  if (std::pow(10.0, e) == std::abs(v) && (e >= 4 || e <= -4)) return std::string(v < 0 ? "-" : "") + "1e" + std::to_string(e);
  std::string t = shortest(v);
  for (const char* z : {"e-0", "e+0", "e+"})
    if (const auto at = t.find(z); at != std::string::npos) t.replace(at, std::string(z).size(), z[1] == '-' ? "e-" : "e");
  return t;
}
// a default as the reference writes it: 1.0e10 for shortest's 1e+10 (the YAML spelling)
std::string doc_num(double v) {
  std::string t = shortest(v);
  const auto e = t.find('e');
  if (e == std::string::npos) return t;
  std::string mant = t.substr(0, e), exp = t.substr(e + 1);
  if (mant.find('.') == std::string::npos) mant += ".0";
  if (!exp.empty() && exp[0] == '+') exp.erase(0, 1);
  return mant + "e" + exp;
}
std::string code_list(const std::vector<std::string>& names, const char* last_join) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i == 0 ? "" : i + 1 == names.size() ? last_join : ", ") + ("`" + names[i] + "`");
  return s;
}
}  // namespace

std::vector<std::string> estimator_reference_rows() {
  const auto kinds = control::estimator_kinds();
  std::vector<std::string> names;
  for (const control::EstimatorKind* k : kinds) names.emplace_back(k->name);
  std::vector<std::string> rows;
  rows.push_back("| `controller.estimator.type` | " + code_list(names, " or ") + " | – | – | `" +
                 to_string(EstimatorConfig{}.type) + "` | the estimator |");
  // each key once, in the order the kinds list them, with every kind that reads it
  std::vector<std::string> done;
  for (const control::EstimatorKind* k : kinds) {
    for (const ParamSpec& p : k->params) {
      if (std::find(done.begin(), done.end(), p.key) != done.end()) continue;
      done.emplace_back(p.key);
      std::vector<std::string> readers;
      for (const control::EstimatorKind* o : kinds)
        if (param_index(o->params, p.key) >= 0) readers.emplace_back(o->name);
      std::string type, range, dflt;
      if (p.type == ParamType::number) {
        type = "number";
        range = std::string(p.lo_open ? "(" : "[") + bound(p.lo) + ", " + bound(p.hi) + "]";
        dflt = doc_num(p.def[0]);
      } else {
        type = "3×3 matrix";
        range = p.type == ParamType::covariance ? "symmetric, positive semidefinite" : "symmetric, positive definite";
        dflt = mat(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(p.def.data()), doc_num);
      }
      rows.push_back("| `controller.estimator." + std::string(p.key) + "` | " + type + " | " + p.unit + " | " + range +
                     "; " + code_list(readers, ", ") + " only | `" + dflt + "` | " + p.doc + " |");
    }
  }
  return rows;
}

namespace {
std::string range_text(const ParamSpec& p) {
  const std::string r = std::isinf(p.hi) ? std::string(p.lo_open ? "> " : ">= ") + bound(p.lo)
                                         : std::string(p.lo_open ? "(" : "[") + bound(p.lo) + ", " + bound(p.hi) +
                                               (p.hi_open ? ")" : "]");
  std::string t;
  switch (p.type) {
    case ParamType::choice: break;
    case ParamType::number_list:
      t = "1 to " + std::to_string(p.max_items) + ", each " + r + (p.increasing ? ", increasing" : "");
      break;
    case ParamType::vec3_list: t = "1 to " + std::to_string(p.max_items) + ", each coordinate " + r; break;
    case ParamType::number:
    case ParamType::integer: t = r; break;
    case ParamType::vec3: t = "each " + r; break;
    case ParamType::matrix: t = "entries in " + r; break;
    case ParamType::covariance: t = "symmetric, positive semidefinite"; break;
    case ParamType::covariance_definite: t = "symmetric, positive definite"; break;
    case ParamType::records:
    case ParamType::tet_mesh:
    case ParamType::map: break;
  }
  const auto add = [&](const std::string& more) { t += (t.empty() ? "" : ", ") + more; };
  if (p.at_least) add(std::string(">= `") + p.at_least + "`");
  if (p.note) add(p.note);
  return t;
}
std::string type_text(const ParamSpec& p) {
  if (p.type == ParamType::choice) {
    std::vector<std::string> n(p.choices, p.choices + p.choice_count);
    return code_list(n, " or ");
  }
  switch (p.type) {
    case ParamType::number_list: return "list of numbers";
    case ParamType::vec3_list: return "list of 3-number lists";
    case ParamType::number: return "number";
    case ParamType::integer: return "integer";
    case ParamType::vec3: return "3 numbers";
    case ParamType::records: return "list of maps";
    case ParamType::tet_mesh: return "path";
    case ParamType::map: return "map";
    default: return "3×3 matrix";
  }
}
// a list of maps in flow style, as the reference writes a default
std::string records_text(std::span<const ParamSpec> fields, const std::vector<ParamValues>& records) {
  std::string t = "[";
  for (std::size_t r = 0; r < records.size(); ++r) {
    const ParamValues v = values_for(records[r], fields);
    t += r ? ", {" : "{";
    for (std::size_t k = 0; k < fields.size(); ++k)
      t += (k ? ", " : "") + std::string(fields[k].key) + ": " + value_text(fields, k, v, doc_num);
    t += "}";
  }
  return t + "]";
}
// each type's value, or the one value they share: `v` or foam `a`; rectal `b`
std::string per_type(const std::vector<std::pair<std::string, std::string>>& values) {
  bool same = true;
  for (const auto& [t, v] : values) same &= v == values.front().second;
  if (same) return "`" + values.front().second + "`";
  std::string s;
  for (std::size_t i = 0; i < values.size(); ++i) s += (i ? "; " : "") + values[i].first + " `" + values[i].second + "`";
  return s;
}
}  // namespace

std::vector<std::string> orifice_reference_rows() {
  // the types of each kind, in orifices.def's order
  std::vector<const orifice::Kind*> kinds;
  std::vector<std::vector<OrificeType>> types;
  std::vector<std::string> names;
  for (std::size_t t = 0; t < std::size(kOrificeNames); ++t) {
    const auto type = static_cast<OrificeType>(t);
    names.emplace_back(kOrificeNames[t]);
    const orifice::Kind* k = &orifice::kind_of(type);
    const auto at = std::find(kinds.begin(), kinds.end(), k);
    if (at == kinds.end()) {
      kinds.push_back(k);
      types.push_back({type});
    } else {
      types[static_cast<std::size_t>(at - kinds.begin())].push_back(type);
    }
  }
  const auto type_names = [&](const std::vector<OrificeType>& ts, const char* last) {
    std::vector<std::string> n;
    for (OrificeType t : ts) n.emplace_back(to_string(t));
    return code_list(n, last);
  };
  std::vector<std::string> rows;
  std::string what;
  for (std::size_t k = 0; k < kinds.size(); ++k)
    what += (k ? "; " : "") + type_names(types[k], ", ") + ": " + kinds[k]->summary();
  rows.push_back("| `orifice.type` | " + code_list(names, " or ") + " | – | – | `" + to_string(OrificeConfig{}.type) +
                 "` | " + what + " |");
  std::vector<std::pair<std::string, std::string>> points;
  for (std::size_t t = 0; t < std::size(kOrificeNames); ++t)
    points.emplace_back(kOrificeNames[t], vec(orifice::default_config(static_cast<OrificeType>(t)).point, doc_num));
  rows.push_back("| `orifice.point` | 3 numbers | m | \\|point\\| <= 5 | " + per_type(points) +
                 " | the fulcrum A, or the channel's entry (foam: the band's near face; rectal: the anal verge), "
                 "robot frame |");
  rows.push_back("| `orifice.axis` | 3 numbers | – | non-zero (normalised) | `" + vec(OrificeConfig{}.axis, doc_num) +
                 "` | the channel's direction into the body; also the axis the CSV's `e_axial` is taken along |");
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    const orifice::Kind& kind = *kinds[k];
    const std::string only = type_names(types[k], " and ") + " only";
    std::string base = "orifice.";
    if (*kind.block()) {
      base += std::string(kind.block()) + ".";
      rows.push_back("| `orifice." + std::string(kind.block()) + "` | map | – | " + only + " | – | " + kind.summary() +
                     " |");
    }
    const std::span<const ParamSpec> params = kind.params();
    for (std::size_t i = 0; i < params.size(); ++i) {
      const ParamSpec& p = params[i];
      std::vector<std::pair<std::string, std::string>> dflt;
      for (OrificeType t : types[k]) {
        const OrificeConfig c = orifice::default_config(t);
        const bool listed = p.type == ParamType::number_list || p.type == ParamType::vec3_list;
        dflt.emplace_back(to_string(t), p.type == ParamType::records ? records_text(p.field_list(), c.records)
                                        : listed ? (orifice::list(c, p.key).empty() ? std::string("none")
                                                                                    : list_text(p, orifice::list(c, p.key), doc_num))
                                                 : value_text(params, i, orifice::values_of(c), doc_num));
      }
      std::string range = range_text(p);
      if (!*kind.block()) range += (range.empty() ? "" : "; ") + only;
      if (range.empty()) range = "–";
      // a list no type writes has no default value: it is simply left out
      bool unwritten = p.type == ParamType::number_list || p.type == ParamType::vec3_list;
      for (const auto& [t, v] : dflt) unwritten = unwritten && v == "none";
      unwritten = unwritten || p.type == ParamType::tet_mesh;  // no type ships a mesh file
      if (p.type == ParamType::records) {  // an optional list of maps no type writes
        bool none = true;
        for (const auto& [t, v] : dflt) none = none && v == "[]";
        unwritten = unwritten || none;
      }
      rows.push_back("| `" + base + p.key + "` | " + type_text(p) + " | " + p.unit + " | " + range + " | " +
                     (unwritten ? std::string("none") : per_type(dflt)) + " | " + p.doc + " |");
      for (const ParamSpec& f : p.field_list())
        rows.push_back("| `" + base + p.key + "[]." + f.key + "` | " + type_text(f) + " | " + f.unit + " | " +
                       range_text(f) + " | that map's | " + f.doc + " |");
    }
  }
  return rows;
}

std::vector<std::string> sensor_reference_rows() {
  struct RoleDoc {
    sensor::Role role;
    const char* unwritten;
    const char* what;
  };
  constexpr RoleDoc kRoleDocs[] = {
      {sensor::Role::tip, "perfect", "a tracker on the tip, robot frame"},
      {sensor::Role::target, "perfect", "the image of the target"},
      {sensor::Role::encoders, "exact", "the joint encoders"},
  };
  std::vector<std::string> rows;
  for (const RoleDoc& rd : kRoleDocs) {
    const std::string base = std::string("sensors.") + sensor::to_string(rd.role);
    std::vector<SensorType> kinds;
    std::vector<std::string> names, what;
    for (std::size_t t = 0; t < std::size(kSensorNames); ++t)
      if (sensor::kind_of(static_cast<SensorType>(t)).fills(rd.role)) {
        kinds.push_back(static_cast<SensorType>(t));
        names.emplace_back(kSensorNames[t]);
        what.push_back("`" + names.back() + "`: " + sensor::kind_of(kinds.back()).summary());
      }
    std::string all;
    for (std::size_t i = 0; i < what.size(); ++i) all += (i ? "; " : "") + what[i];
    rows.push_back("| `" + base + "` | map | – | – | " + rd.unwritten + " | " + rd.what + " |");
    rows.push_back("| `" + base + ".type` | " + code_list(names, " or ") + " | – | – | `" +
                   to_string(sensor::default_type(rd.role)) + "` | " + all + " |");
    // each key once, with its kinds when the role has several
    std::vector<std::string> done;
    const auto row = [&](const std::string& key, const ParamSpec& p, const std::string& only, const std::string& dv) {
      std::string range = range_text(p);
      if (!only.empty()) range += (range.empty() ? "" : "; ") + only;
      if (range.empty()) range = "–";
      rows.push_back("| `" + base + "." + key + "` | " + type_text(p) + " | " + p.unit + " | " + range + " | " + dv +
                     " | " + p.doc + " |");
    };
    const auto default_text = [](const ParamSpec& p, std::span<const ParamSpec> params, std::size_t i,
                                 const ParamValues& dv) -> std::string {
      if (p.required) return "required";
      if (p.default_doc) return p.default_doc;
      if (p.type == ParamType::map) return "–";
      return "`" + value_text(params, i, dv, doc_num) + "`";
    };
    for (SensorType t : kinds) {
      const sensor::Kind& kind = sensor::kind_of(t);
      const std::span<const ParamSpec> params = kind.params();
      const ParamValues dv = param_defaults(params);
      for (std::size_t i = 0; i < params.size(); ++i) {
        const ParamSpec& p = params[i];
        if (std::find(done.begin(), done.end(), p.key) != done.end()) continue;
        done.emplace_back(p.key);
        // a key the role refuses: the parser says why (its row says so too)
        if (const char* why = kind.refuses(rd.role, p.key)) {
          rows.push_back("| `" + base + "." + p.key + "` | – | – | – | – | not for the " + sensor::to_string(rd.role) +
                         ": " + why + " (an error here) |");
          continue;
        }
        std::vector<std::string> readers;
        for (SensorType u : kinds)
          if (param_index(sensor::kind_of(u).params(), p.key) >= 0) readers.emplace_back(to_string(u));
        const std::string only = kinds.size() > 1 ? code_list(readers, ", ") + " only" : "";
        row(p.key, p, only, default_text(p, params, i, dv));
        const std::span<const ParamSpec> fields = p.field_list();
        if (p.type != ParamType::map) continue;
        const ParamValues fv = param_defaults(fields);
        for (std::size_t k = 0; k < fields.size(); ++k)
          row(std::string(p.key) + "." + fields[k].key, fields[k], "", default_text(fields[k], fields, k, fv));
      }
    }
  }
  return rows;
}

std::vector<std::string> target_reference_rows() {
  std::vector<std::string> names, what;
  for (std::size_t t = 0; t < std::size(kTargetNames); ++t) {
    names.emplace_back(kTargetNames[t]);
    what.push_back("`" + names.back() + "`: " + target::kind_of(static_cast<TargetType>(t)).summary());
  }
  std::string all;
  for (std::size_t i = 0; i < what.size(); ++i) all += (i ? "; " : "") + what[i];
  std::vector<std::string> rows;
  rows.push_back("| `target.type` | " + code_list(names, " or ") + " | – | – | `" + to_string(TargetConfig{}.type) +
                 "` | " + all + " |");
  std::vector<std::string> done;
  for (std::size_t t = 0; t < std::size(kTargetNames); ++t) {
    const std::span<const ParamSpec> params = target::kind_of(static_cast<TargetType>(t)).params();
    const ParamValues dv = param_defaults(params);
    for (std::size_t i = 0; i < params.size(); ++i) {
      const ParamSpec& p = params[i];
      if (std::find(done.begin(), done.end(), p.key) != done.end()) continue;
      done.emplace_back(p.key);
      std::vector<std::string> readers;
      for (std::size_t u = 0; u < std::size(kTargetNames); ++u)
        if (param_index(target::kind_of(static_cast<TargetType>(u)).params(), p.key) >= 0)
          readers.emplace_back(kTargetNames[u]);
      const std::string only = code_list(readers, ", ") + " only";
      const std::string range = range_text(p);
      const std::string dflt = p.required ? "required for " + code_list(readers, ", ")
                                          : "`" + value_text(params, i, dv, doc_num) + "`";
      rows.push_back("| `target." + std::string(p.key) + "` | " + type_text(p) + " | " + p.unit + " | " +
                     (range.empty() ? only : range + "; " + only) + " | " + dflt + " | " + p.doc + " |");
    }
  }
  rows.push_back("| `target.feed_forward` | true or false | – | – | `false` | the tip law adds the target's velocity, "
                 "brought to W through Ĵ, times `kd` |");
  return rows;
}

}  // namespace keyhole
