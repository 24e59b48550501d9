// The resolved scene (scene.resolved.yaml): every key of a validated Scene written
// out, defaults included, so that reading it back gives the same Scene and a run of
// it the same outputs. Numbers are written in their shortest round-trip form, which
// the parser reads back to the same double.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <string>

#include <yaml-cpp/yaml.h>

#include "parse/parse.hpp"

#include "control/estimator.hpp"

namespace keyhole {
namespace {

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// a vector or matrix with its numbers as `f` writes them (num: the resolved scene's)
std::string vec(const Vec3& v, std::string (*f)(double) = num) {
  return "[" + f(v[0]) + ", " + f(v[1]) + ", " + f(v[2]) + "]";
}

template <std::size_t N>
std::string list(const std::array<double, N>& a) {
  std::string s = "[";
  for (std::size_t i = 0; i < N; ++i) s += (i ? ", " : "") + num(a[i]);
  return s + "]";
}

std::string mat(const Mat3& m, std::string (*f)(double) = num) {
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

void controller(Out& o, int d, const ControllerConfig& c) {
  o.key(d, "type", to_string(c.type));
  o.key(d, "kp", num(c.kp));
  o.key(d, "ki", num(c.ki));
  o.key(d, "kd", num(c.kd));
  o.key(d, "J_hat0", mat(c.J_hat0));
  o.key(d, "broyden");
  o.key(d + 1, "alpha", num(c.broyden.alpha));
  o.key(d + 1, "r_eps", num(c.broyden.r_eps));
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
    o.key(d + 1, p.key, p.type == ParamType::number ? num(param_number(v, params, p.key)) : mat(param_matrix(v, params, p.key)));
}

// each key the parser reads for this type (it refuses the others)
void target(Out& o, int d, const TargetConfig& g) {
  o.key(d, "type", to_string(g.type));
  o.key(d, "feed_forward", g.feed_forward ? "true" : "false");
  if (g.type == TargetType::path) {
    std::string t = "[", p = "[";
    for (std::size_t i = 0; i < g.times.size(); ++i) t += (i ? ", " : "") + num(g.times[i]);
    for (std::size_t i = 0; i < g.points.size(); ++i) p += (i ? ", " : "") + vec(g.points[i]);
    o.key(d, "times", t + "]");
    o.key(d, "points", p + "]");
    o.key(d, "interpolation", g.cubic ? "cubic" : "linear");
  }
  if (g.type == TargetType::sine) {
    o.key(d, "amplitude", vec(g.amplitude));
    o.key(d, "frequency_hz", num(g.frequency_hz));
    o.key(d, "phase_rad", num(g.phase_rad));
  }
  if (g.type == TargetType::tissue) {
    o.key(d, "point", vec(g.point));
    o.key(d, "nodes", std::to_string(g.nodes));
  }
}

bool moving(const TargetConfig& g) { return g.type != TargetType::static_target || g.feed_forward; }

void sensor(Out& o, int d, const char* name, const SensorConfig& c) {
  if (!c.enabled) return;
  o.key(d, name);
  if (c.rate_hz > 0.0) o.key(d + 1, "rate_hz", num(c.rate_hz));  // 0 (every step) is unwritable
  o.key(d + 1, "latency_s", num(c.latency_s));
  o.key(d + 1, "noise_sd", num(c.noise_sd));
  o.key(d + 1, "dropout", num(c.dropout));
  if (c.frame != SensorFrame::probe) return;  // robot, the default, stays implicit
  o.key(d + 1, "frame", "probe");
  if (c.fov.shape == FovShape::none) return;
  o.key(d + 1, "fov");
  if (c.fov.shape == FovShape::box) {
    o.key(d + 2, "shape", "box");
    o.key(d + 2, "half_size", vec(c.fov.half_size));
  } else {
    o.key(d + 2, "shape", "cone");
    o.key(d + 2, "axis", vec(c.fov.axis));
    o.key(d + 2, "half_angle_rad", num(c.fov.half_angle_rad));
    o.key(d + 2, "range", num(c.fov.range));
  }
}

// a mesh path as it resolves from anywhere: absolute; empty for a built-in one
std::string mesh(const std::string& path, const std::string& builtin) {
  if (path.empty() || path == builtin) return "";
  return str(std::filesystem::absolute(path).lexically_normal().string());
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
  o.key(1, "duration", num(s.duration));
  o.key(1, "dt", num(s.dt));
  o.key(1, "settle");
  o.key(2, "max", num(s.settle));
  o.key(2, "tip_speed", num(s.settle_rest.tip_speed));
  o.key(2, "network_rate", num(s.settle_rest.network_rate));
  o.key(2, "hold", num(s.settle_rest.hold));

  const RobotConfig& r = s.robot;
  o.key(0, "robot");
  o.key(1, "q0", list(r.q0));
  o.key(1, "joint_damping", list(r.joint_damping));
  o.key(1, "q_min", list(r.q_min));
  o.key(1, "q_max", list(r.q_max));
  o.key(1, "gravity_compensation", num(r.gravity_compensation));
  o.key(1, "gravity", vec(r.gravity));
  o.key(1, "wrist", to_string(r.wrist));
  if (r.limited()) {  // off by default: absent, so older resolved scenes read the same
    o.key(1, "torque_limit", list(r.torque_limit));
    o.key(1, "speed_limit", list(r.speed_limit));
  }
  o.key(1, "links");
  for (const LinkParams& l : r.links) {
    o.item(2, "mass", num(l.mass));
    o.key(3, "com", vec(l.com));
    o.key(3, "inertia", vec(l.inertia));
  }

  const InstrumentConfig& ins = s.instrument;
  o.key(0, "instrument");
  o.key(1, "length", num(ins.length));
  o.key(1, "axis", vec(ins.axis));
  o.key(1, "mass", num(ins.mass));
  o.key(1, "com_distance", num(ins.com_distance));
  o.key(1, "inertia", vec(ins.inertia));
  o.key(1, "radius", num(ins.radius));

  const OrificeConfig& of = s.orifice;
  o.key(0, "orifice");
  o.key(1, "type", to_string(of.type));
  o.key(1, "point", vec(of.point));
  o.key(1, "axis", vec(of.axis));
  if (of.type == OrificeType::jacobian) o.key(1, "jacobian", mat(of.jacobian));
  if (of.type == OrificeType::fulcrum) {
    o.key(1, "fulcrum");
    o.key(2, "stiffness", num(of.fulcrum.stiffness));
    o.key(2, "damping", num(of.fulcrum.damping));
    o.key(2, "axial_damping", num(of.fulcrum.axial_damping));
  }
  if (of.type == OrificeType::foam || of.type == OrificeType::rectal) {
    const NetworkConfig& n = of.network;
    o.key(1, "network");
    o.key(2, "spacing", num(n.spacing));
    o.key(2, "spokes", std::to_string(n.spokes));
    o.key(2, "outer_radius", num(n.outer_radius));
    o.key(2, "relaxation_time", num(n.relaxation_time));
    o.key(2, "contact_stiffness", num(n.contact_stiffness));
    o.key(2, "lateral_damping", num(n.lateral_damping));
    o.key(2, "friction", num(n.friction));
    o.key(2, "static_friction", num(n.static_friction));
    o.key(2, "friction_stiffness", num(n.friction_stiffness));
    o.key(2, "long_term_ratio", num(n.long_term_ratio));
    o.key(2, "creep_time", num(n.creep_time));
    o.key(2, "axial_damping", num(n.axial_damping));
    o.key(2, "plateau_strain", num(n.plateau_strain));
    o.key(2, "plateau_ratio", num(n.plateau_ratio));
    if (!n.sections.empty()) {
      o.key(2, "sections");
      for (const NetworkSection& sec : n.sections) {
        o.item(3, "length", num(sec.length));
        o.key(4, "wall_radius", num(sec.wall_radius));
        o.key(4, "modulus", num(sec.modulus));
        o.key(4, "wall_modulus", num(sec.wall_modulus));
        o.key(4, "wall_thickness", num(sec.wall_thickness));
        o.key(4, "anchor_modulus",
              vec(Vec3(sec.anchor_lateral, sec.anchor_anterior, sec.anchor_posterior)));
      }
    }
  }

  o.key(0, "controller");
  controller(o, 1, s.controller);

  o.key(0, "metrics");
  o.key(1, "tolerance", num(s.metrics.tolerance));
  o.key(1, "force_limit", num(s.metrics.force_limit));
  if (s.metrics.divergence) o.key(1, "divergence", num(*s.metrics.divergence));

  if (s.sensors.any()) {
    o.key(0, "sensors");
    sensor(o, 1, "tip", s.sensors.tip);
    sensor(o, 1, "target", s.sensors.target);
    if (s.sensors.encoder_resolution > 0.0) {
      o.key(1, "encoders");
      o.key(2, "resolution_rad", num(s.sensors.encoder_resolution));
    }
  }
  if (moving(s.target)) {
    o.key(0, "target");
    target(o, 1, s.target);
  }

  o.key(0, "output");
  o.key(1, "log_dt", num(s.log_dt));
  if (s.probe_dt > 0.0) o.key(1, "probe_dt", num(s.probe_dt));
  o.key(1, "probe_hold", num(s.probe_hold));

  if (s.render.enabled) {
    const RenderConfig& rc = s.render;
    o.key(0, "render");
    std::string times = "[";
    for (std::size_t i = 0; i < rc.times.size(); ++i) times += (i ? ", " : "") + num(rc.times[i]);
    if (!rc.times.empty() || !rc.video) o.key(1, "times", times + "]");
    o.key(1, "width", std::to_string(rc.width));
    o.key(1, "height", std::to_string(rc.height));
    if (rc.video) {
      o.key(1, "video");
      o.key(2, "fps", num(rc.video->fps));
      o.key(2, "speed", num(rc.video->speed));
      o.key(2, "width", std::to_string(rc.video->width));
      o.key(2, "height", std::to_string(rc.video->height));
      o.key(2, "format", to_string(rc.video->format));
    }
    if (rc.camera) {
      o.key(1, "camera");
      o.key(2, "position", vec(rc.camera->position));
      o.key(2, "look_at", vec(rc.camera->look_at));
      o.key(2, "fov", num(rc.camera->fov_deg));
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
    o.key(1, "distance", num(c.distance));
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
      target(o, 3, t.target);
    }
  }
  return o.text();
}

namespace {
// a range's end as the reference writes it: 1000, 1e20
std::string bound(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e6) return std::to_string(static_cast<long long>(v));
  const int e = static_cast<int>(std::lround(std::log10(std::abs(v))));
  if (std::pow(10.0, e) == std::abs(v)) return std::string(v < 0 ? "-" : "") + "1e" + std::to_string(e);
  return num(v);
}
// a default as the reference writes it: 1.0e10 for num's 1e+10 (the YAML spelling)
std::string doc_num(double v) {
  std::string t = num(v);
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

}  // namespace keyhole
