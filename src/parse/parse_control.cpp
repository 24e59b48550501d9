// The scene reader: controllers, estimators, sensors, targets, metrics, outputs, probes, trials.
#include "parse/parse_reader.hpp"

#include "control/estimator.hpp"
#include "target/target.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "control/linalg.hpp"

namespace keyhole::scene_detail {

void Reader::controller(const SNode& n, const std::string& path, ControllerConfig& c) {
  if (!open_map(n, path, {"type", "kp", "ki", "kd", "J_hat0", "broyden", "estimator", "anti_windup"})) return;
  if (const SNode* v = n.find("anti_windup")) boolean(*v, join(path, "anti_windup"), c.anti_windup);
  if (const SNode* t = n.find("type")) {
    const int k = choice(*t, join(path, "type"), kControllerNames);
    if (k >= 0) c.type = static_cast<ControllerType>(k);
  }
  if (const SNode* v = n.find("kp")) number(*v, join(path, "kp"), closed(0, 1e5), c.kp);
  if (const SNode* v = n.find("ki")) number(*v, join(path, "ki"), closed(0, 1e5), c.ki);
  if (const SNode* v = n.find("kd")) number(*v, join(path, "kd"), closed(0, 1e5), c.kd);
  if (const SNode* j = n.find("J_hat0")) {
    const std::string jpath = join(path, "J_hat0");
    Mat3 m;
    if (mat3(*j, jpath, m)) {
      // Checked where written: that is the matrix every trial using it inverts. The
      // ratio is invariant to scaling a row; scaled first, huge rows cannot overflow.
      Mat3 scaled = m;
      for (int i = 0; i < 3; ++i) {
        const double big = scaled.row(i).cwiseAbs().maxCoeff();
        if (big > 0) scaled.row(i) /= big;
      }
      const double ratio = control::hadamard_ratio(scaled);
      if (!(ratio >= control::kSingularRatio))
        error(j->loc, jpath,
              "J_hat0 is singular (or nearly): the controller must invert it (Hadamard ratio " +
                  shortest(ratio) + " < " + shortest(control::kSingularRatio) + ")");
      else
        c.J_hat0 = m;
    }
  }
  if (const SNode* b = n.find("broyden")) {
    const std::string bpath = join(path, "broyden");
    if (open_map(*b, bpath, {"alpha", "r_eps", "increment"})) {
      if (const SNode* v = b->find("alpha"))
        number(*v, join(bpath, "alpha"), left_open(0, 1), c.broyden.alpha);
      if (const SNode* v = b->find("r_eps"))
        number(*v, join(bpath, "r_eps"), closed(0, 0.1), c.broyden.r_eps);
      if (const SNode* v = b->find("increment")) {
        const int k = choice(*v, join(bpath, "increment"), {"consecutive", "accumulated"});
        if (k >= 0) c.broyden.increment = static_cast<Increment>(k);
      }
    }
  }
  if (const SNode* e = n.find("estimator")) estimator(*e, join(path, "estimator"), c);
}

bool Reader::covariance(const SNode& n, const std::string& path, bool definite, Mat3& out) {
  Mat3 m;
  if (!mat3(n, path, m)) return false;
  if (!(m - m.transpose()).isZero(1e-12 * std::max(1.0, m.cwiseAbs().maxCoeff()))) {
    error(n.loc, path, "must be symmetric");
    return false;
  }
  const Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(m, Eigen::EigenvaluesOnly).eigenvalues();
  const double tol = 1e-12 * std::max(1.0, m.cwiseAbs().maxCoeff());
  if (definite ? !(ev.minCoeff() > 0.0) : !(ev.minCoeff() >= -tol)) {
    error(n.loc, path, std::string("must be positive ") + (definite ? "definite" : "semidefinite") +
                           " (smallest eigenvalue " + shortest(ev.minCoeff()) + ")");
    return false;
  }
  out = m;
  return true;
}

void Reader::estimator(const SNode& n, const std::string& path, ControllerConfig& c) {
  // every kind's keys are known here: a key of another kind is "not used", not unknown
  std::vector<const char*> keys{"type"};
  for (const control::EstimatorKind* k : control::estimator_kinds())
    for (const ParamSpec& p : k->params)
      if (std::none_of(keys.begin(), keys.end(), [&](const char* s) { return std::string_view(s) == p.key; }))
        keys.push_back(p.key);
  if (!open_map(n, path, keys)) return;
  if (c.type == ControllerType::wrist) {
    error(n.loc, path, "the wrist law is open loop at the tip and estimates nothing: give the estimator to type: adaptive");
    return;
  }
  EstimatorConfig& e = c.estimator;
  if (const SNode* t = n.find("type")) {
    const int k = choice(*t, join(path, "type"), kEstimatorNames);
    if (k >= 0) e.type = static_cast<EstimatorType>(k);
  }
  // a kind with other keys starts from its defaults; one with the same keys keeps
  // what an outer map set (a trial's map overrides the scene's key by key)
  const control::EstimatorKind& kind = control::estimator_kind(e.type);
  e.values = control::estimator_values(e);
  kind_params(n, path, kind.params, keys, std::string("not used by the ") + kind.name + " estimator", e.values);
}

void Reader::kind_params(const SNode& n, const std::string& path, std::span<const ParamSpec> params,
                         std::span<const char* const> known, const std::string& not_used, ParamValues& out) {
  for (const SEntry& en : n.entries) {
    if (en.key == "type") continue;
    const std::string kpath = join(path, en.key);
    const int i = param_index(params, en.key);
    if (i < 0) {
      // an unknown key was reported by open_map already
      if (std::any_of(known.begin(), known.end(), [&](const char* k) { return en.key == k; }))
        error(en.value.loc, kpath, not_used);
      continue;
    }
    param_value(en.value, kpath, params, static_cast<std::size_t>(i), out, nullptr);
  }
}

bool Reader::whole_steps(const SNode& n, const std::string& path, double v, const Scene& s, const char* what) {
  if (!dt_ok_) return true;
  const double steps = v / s.dt;
  if (std::abs(steps - std::round(steps)) > 1e-9 * std::max(1.0, steps)) {
    error(n.loc, path, std::string(what) + " must be a whole number of time.dt = " + shortest(s.dt) +
                           " (got " + clip(n.text) + ", " + shortest(steps) + " steps)");
    return false;
  }
  return true;
}

void Reader::sensor(const SNode& n, sensor::Role role, const Scene& s, SensorConfig& c) {
  const std::string path = std::string("sensors.") + sensor::to_string(role);
  // the kinds that can fill the role, and every key of theirs
  std::vector<const char*> names, keys{"type"};
  for (std::size_t t = 0; t < std::size(kSensorNames); ++t) {
    const sensor::Kind& k = sensor::kind_of(static_cast<SensorType>(t));
    if (!k.fills(role)) continue;
    names.push_back(kSensorNames[t]);
    for (const ParamSpec& p : k.params())
      if (std::find_if(keys.begin(), keys.end(), [&](const char* q) { return std::string_view(q) == p.key; }) ==
          keys.end())
        keys.push_back(p.key);
  }
  if (!open_map(n, path, keys)) return;
  // another kind starts from its own defaults; the same kind keeps what an outer map set
  SensorType type = c.enabled ? c.type : sensor::default_type(role);
  if (const SNode* t = n.find("type")) {
    const int k = choice(*t, join(path, "type"), names);
    if (k >= 0) type = static_cast<SensorType>(std::find(std::begin(kSensorNames), std::end(kSensorNames),
                                                         std::string_view(names[static_cast<std::size_t>(k)])) -
                                               std::begin(kSensorNames));
  }
  if (!c.enabled || type != c.type) c = sensor::config(type);
  const sensor::Kind& kind = sensor::kind_of(c.type);
  const std::span<const ParamSpec> params = kind.params();
  c.values = values_for(c.values, params);
  for (const SEntry& en : n.entries) {
    if (en.key == "type") continue;
    const int i = param_index(params, en.key);
    if (i < 0) {
      if (std::find_if(keys.begin(), keys.end(), [&](const char* q) { return en.key == q; }) != keys.end())
        error(en.value.loc, join(path, en.key), "a " + std::string(to_string(c.type)) + " sensor has no '" + en.key + "'");
      continue;  // unknown: reported by open_map
    }
    if (const char* why = kind.refuses(role, en.key)) {
      error(en.value.loc, join(path, en.key), why);
      continue;
    }
    param_value(en.value, join(path, en.key), params, static_cast<std::size_t>(i), c.values, nullptr);
  }
  kind.finish(s, c);
}

void Reader::sensors(const SNode& n, Scene& s) {
  if (!open_map(n, "sensors", {"tip", "target", "encoders"})) return;
  for (sensor::Role r : sensor::kRoles)
    if (const SNode* t = n.find(sensor::to_string(r))) sensor(*t, r, s, sensor::of(s.sensors, r));
}

bool Reader::boolean(const SNode& n, const std::string& path, bool& out) {
  if (n.is_scalar() && n.plain && (n.text == "true" || n.text == "false")) {
    out = n.text == "true";
    return true;
  }
  error(n.loc, path, "expected true or false, got " + describe(n));
  return false;
}

void Reader::target(const SNode& n, const std::string& path, const Scene& s, TargetConfig& g) {
  // every kind's keys, and the types that have each
  std::vector<const char*> keys{"type", "feed_forward"};
  std::vector<std::vector<std::string>> owners(2);
  for (std::size_t t = 0; t < std::size(kTargetNames); ++t)
    for (const ParamSpec& p : target::kind_of(static_cast<TargetType>(t)).params()) {
      auto at = std::find_if(keys.begin(), keys.end(), [&](const char* k) { return std::string_view(k) == p.key; });
      if (at == keys.end()) {
        keys.push_back(p.key);
        owners.emplace_back();
        at = keys.end() - 1;
      }
      owners[static_cast<std::size_t>(at - keys.begin())].emplace_back(kTargetNames[t]);
    }
  if (!open_map(n, path, keys)) return;
  if (const SNode* t = n.find("type")) {
    const int k = choice(*t, join(path, "type"), kTargetNames);
    // another kind starts from its own defaults; the same kind keeps what an outer map set
    if (k >= 0 && static_cast<TargetType>(k) != g.type) {
      const bool ff = g.feed_forward;
      g = target::config(static_cast<TargetType>(k));
      g.feed_forward = ff;
    }
  }
  if (const SNode* v = n.find("feed_forward")) {
    if (boolean(*v, join(path, "feed_forward"), g.feed_forward) && g.feed_forward &&
        sensor::probe_image(s.sensors))
      error(v->loc, join(path, "feed_forward"), "the target's velocity is not seen with sensors.target.frame: probe (the image gives target - T only)");
  }
  const std::span<const ParamSpec> params = target::kind_of(g.type).params();
  g.values = values_for(g.values, params);
  if (g.lists.size() != empty_lists(params).size()) g.lists = empty_lists(params);
  for (const SEntry& en : n.entries) {
    const auto at = std::find_if(keys.begin() + 2, keys.end(), [&](const char* k) { return en.key == k; });
    if (at == keys.end()) continue;  // type, feed_forward, or unknown (reported)
    const int i = param_index(params, en.key);
    if (i < 0) {
      const std::vector<std::string>& types = owners[static_cast<std::size_t>(at - keys.begin())];
      std::string list;
      for (std::size_t k = 0; k < types.size(); ++k) list += (k ? " or " : "") + types[k];
      error(en.value.loc, join(path, en.key), "only a " + list + " target has '" + en.key + "'");
      continue;
    }
    param_value(en.value, join(path, en.key), params, static_cast<std::size_t>(i), g.values, nullptr, &g.lists);
  }
}

void Reader::target_checks(const SNode& root, const Scene& s) {
  std::vector<KeyProblem> problems;
  target::kind_of(s.target.type).check(s, s.target, "target", problems);
  for (std::size_t i = 0; i < s.trials.size(); ++i) {
    const std::string at = "trials." + std::to_string(i) + ".target";
    if (at_path(root, at)) target::kind_of(s.trials[i].target.type).check(s, s.trials[i].target, at, problems);
  }
  report(root, problems);
}

void Reader::metrics(const SNode& n, MetricsConfig& m) {
  if (!open_map(n, "metrics", {"tolerance", "divergence", "force_limit"})) return;
  if (const SNode* f = n.find("force_limit")) number(*f, "metrics.force_limit", left_open(0, 1e4), m.force_limit);
  bool tol_ok = true;
  if (const SNode* t = n.find("tolerance"))
    tol_ok = number(*t, "metrics.tolerance", left_open(0, 1), m.tolerance);
  if (const SNode* d = n.find("divergence")) {
    double v = 0;
    if (number(*d, "metrics.divergence", left_open(0, 100), v)) {
      if (tol_ok && !(v > m.tolerance))
        error(d->loc, "metrics.divergence",
              "must be > metrics.tolerance = " + shortest(m.tolerance) + " (got " + d->text + ")");
      else
        m.divergence = v;
    }
  }
}

void Reader::output(const SNode* n, Scene& s) {
  const SNode* log = nullptr;
  if (n && open_map(*n, "output", {"log_dt", "probe_dt", "probe_hold"})) {
    log = n->find("log_dt");
    probe(*n, s);
  }
  if (!log) {
    // Unwritten: keep the default period but fit it to this run's step and length,
    // so a short or coarse scene needs no output section.
    if (duration_ok_ && dt_ok_) s.log_dt = std::clamp(s.log_dt, s.dt, std::max(s.dt, s.duration));
    return;
  }
  double v = 0;
  if (!number(*log, "output.log_dt", {0, kInf, true, false}, v)) return;
  if (dt_ok_ && v < s.dt) {
    error(log->loc, "output.log_dt", "must be >= time.dt = " + shortest(s.dt) + " (got " + log->text + ")");
  } else if (duration_ok_ && v > s.duration) {
    error(log->loc, "output.log_dt",
          "must be <= time.duration = " + shortest(s.duration) + " (got " + log->text + ")");
  } else {
    s.log_dt = v;
  }
}

void Reader::probe(const SNode& n, Scene& s) {
  if (const SNode* v = n.find("probe_dt")) {
    double x = 0;
    if (number(*v, "output.probe_dt", {0, kInf, true, false}, x)) {
      if (dt_ok_ && x < s.dt)
        error(v->loc, "output.probe_dt", "must be >= time.dt = " + shortest(s.dt) + " (got " + v->text + ")");
      else if (duration_ok_ && x > s.duration)
        error(v->loc, "output.probe_dt",
              "must be <= time.duration = " + shortest(s.duration) + " (got " + v->text + ")");
      else
        s.probe_dt = x;
    }
  }
  if (const SNode* v = n.find("probe_hold")) {
    double x = 0;
    if (number(*v, "output.probe_hold", closed(0.01, 10), x)) {
      if (dt_ok_ && x < 10 * s.dt)
        error(v->loc, "output.probe_hold",
              "must be >= 10 time.dt = " + shortest(10 * s.dt) + " to settle (got " + v->text + ")");
      else
        s.probe_hold = x;
    }
  }
}

void Reader::trials(const SNode& n, Scene& s) {
  if (!n.is_sequence()) {
    error(n.loc, "trials", "expected a list of trial maps, got " + describe(n));
    return;
  }
  if (n.items.empty()) {
    error(n.loc, "trials", "must list at least one trial");
    return;
  }
  std::map<std::string, int> first_line;  // trial name -> line of its first use
  for (std::size_t i = 0; i < n.items.size(); ++i) {
    const SNode& t = n.items[i];
    const std::string path = join("trials", i);
    if (!open_map(t, path, {"name", "delta_T", "mode", "controller", "start_offset", "target"})) continue;
    TrialConfig trial;
    trial.loc = t.loc;
    trial.controller = s.controller;
    trial.target = s.target;
    if (const SNode* g = t.find("target")) target(*g, join(path, "target"), s, trial.target);
    if (const SNode* nm = require(t, path, "name")) {
      if (name(*nm, join(path, "name"), false, trial.name)) {
        const auto [it, fresh] = first_line.emplace(trial.name, nm->loc.line);
        if (!fresh)
          error(nm->loc, join(path, "name"),
                "duplicate trial name '" + trial.name + "' (first at line " +
                    std::to_string(it->second) + ")");
        else
          trial_names_.emplace(trial.name, NameAt{nm->loc, join(path, "name")});
      }
    }
    if (const SNode* d = require(t, path, "delta_T")) {
      Vec3 v;
      if (vec3(*d, join(path, "delta_T"), any_finite(), v)) {
        if (v.norm() > 0.2)
          error(d->loc, join(path, "delta_T"),
                "must have |delta_T| <= 0.2 (got " + shortest(v.norm()) + ")");
        else
          trial.delta_T = v;
      }
    }
    if (const SNode* o = t.find("start_offset")) vec3(*o, join(path, "start_offset"), closed(-0.1, 0.1), trial.start_offset);
    if (const SNode* m = t.find("mode")) {
      const int k = choice(*m, join(path, "mode"), {"free", "locked", "adjust"});
      if (k >= 0) trial.mode = static_cast<Mode>(k);
    }
    if (const SNode* c = t.find("controller")) controller(*c, join(path, "controller"), trial.controller);
    s.trials.push_back(std::move(trial));
  }
}

}  // namespace keyhole::scene_detail
