// The scene reader: the whole pass (read), time, robot, instrument, the orifice (by its kind's keys), campaign.
#include "parse/parse_reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "orifice/orifice.hpp"
#include "robot/kinematics.hpp"

namespace keyhole::scene_detail {

void Reader::read(const SNode& root, const std::string& file, Scene& s) {
  s.file = file;
  const std::string stem = std::filesystem::path(file).stem().string();
  if (!stem.empty()) s.name = stem;
  s.trials.clear();
  // the path ends up in summary.json, which must be UTF-8
  if (!valid_utf8(file))
    error(SourceLoc{file, 0, 0}, "", "the scene's path is not valid UTF-8: rename the file");

  if (!open_map(root, "", {"name", "seed", "time", "robot", "instrument", "orifice",
                           "controller", "metrics", "output", "trials", "campaign", "render",
                           "sensors", "target", "sweep", "plots"}))
    return;
  if (const SNode* n = root.find("name")) name(*n, "name", true, s.name);
  else if (!stem.empty()) derived_name(root, stem, s);
  if (const SNode* n = root.find("seed")) uint64(*n, "seed", s.seed);
  if (const SNode* n = require(root, "", "time")) {
    time(*n, s);
  } else {
    duration_ok_ = dt_ok_ = false;
  }
  if (const SNode* n = root.find("robot")) robot(*n, s.robot);
  if (const SNode* n = root.find("instrument")) instrument(*n, s.instrument);
  if (const SNode* n = root.find("orifice")) orifice(*n, file, s.orifice);
  // physical orifices settle the probe in the tissue before t = 0 unless told
  if (!settle_written_ && !orifice::kind_of(s.orifice.type).holds_wrist()) s.settle = 5.0;
  if (const SNode* n = root.find("controller")) controller(*n, "controller", s.controller);
  if (const SNode* n = root.find("metrics")) metrics(*n, s.metrics);
  if (const SNode* n = root.find("sensors")) sensors(*n, s);
  if (const SNode* n = root.find("target")) target(*n, "target", s, s.target);
  output(root.find("output"), s);
  if (const SNode* n = root.find("render")) render(*n, file, s);
  if (const SNode* n = root.find("plots")) plots(*n, s.plots);
  // Last: each trial starts from the scene's controller as written above.
  const SNode* camp = root.find("campaign");
  if (camp) campaign(*camp, s);
  if (const SNode* n = root.find("trials")) trials(*n, s);
  else if (!camp)
    error(root.loc, "trials",
          "missing required key 'trials' (a list of trials), or a 'campaign' that generates them");
  if (camp && s.campaign.enabled) {
    const std::size_t explicit_trials = s.trials.size();
    expand_campaign(s);
    // a generated name must not take an explicit trial's outputs
    for (std::size_t i = explicit_trials; i < s.trials.size(); ++i) {
      const auto it = trial_names_.find(s.trials[i].name);
      if (it != trial_names_.end())
        error(it->second.loc, it->second.path,
              "trial name '" + it->first + "' is also a name the campaign generates");
    }
  }
  if (diags_.empty()) orifice_reach(root, s);
  if (diags_.empty()) kind_checks(root, s);
}

void Reader::orifice_reach(const SNode& root, const Scene& s) {
  const OrificeConfig& o = s.orifice;
  if (o.type == OrificeType::jacobian) return;
  const SNode* orif = root.find("orifice");
  const SNode* at = orif && orif->is_map() ? (orif->find("point") ? orif->find("point") : orif->find("type")) : nullptr;
  const SourceLoc loc = at ? at->loc : orif ? orif->loc : root.loc;
  const robot::KinematicModel m = robot::make_kinematic_model(s.robot, s.instrument);
  const robot::Frames fr = robot::forward(m, robot::Joints(s.robot.q0.data()));
  const Vec3 w0 = fr.wrist();
  const double length = s.instrument.length;
  // figures for a reader: 4 significant digits
  const auto f = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", std::abs(v) < 1e-12 ? 0.0 : v);
    return std::string(b);
  };
  const auto point = [&](const Vec3& v) { return "(" + f(v.x()) + ", " + f(v.y()) + ", " + f(v.z()) + ")"; };
  if (o.type == OrificeType::fulcrum) {
    for (const TrialConfig& t : s.trials) {
      const Vec3 w = w0 + t.start_offset;
      const double d = (o.point - w).norm();
      if (d < length) continue;
      error(loc, "orifice.point",
            "the instrument cannot reach the fulcrum: A = " + point(o.point) + " is " + f(d) +
                " m from W at trial '" + t.name + "''s start, W = " + point(w) +
                ", not less than instrument.length = " + f(length));
      return;  // one trial says it; the others would repeat it
    }
    return;
  }
  // a channel: the tip at the start pose must be inside it
  const Vec3 t0 = robot::tip(m, fr);
  const double depth = (t0 - o.point).dot(o.axis);
  if (depth > 0.0) return;
  error(loc, "orifice.point",
        "the tip at the start pose, T0 = " + point(t0) + ", is not past the channel entry " + point(o.point) +
            " (it is " + f(-depth) + " m before it along orifice.axis): the instrument does not enter the " +
            to_string(o.type) + " channel");
}

void Reader::time(const SNode& n, Scene& s) {
  if (!open_map(n, "time", {"duration", "dt", "settle"})) {
    duration_ok_ = dt_ok_ = false;
    return;
  }
  const SNode* dur = require(n, "time", "duration");
  duration_ok_ = dur && number(*dur, "time.duration", left_open(0, 1e5), s.duration);
  const SNode* dt = n.find("dt");
  if (dt) dt_ok_ = number(*dt, "time.dt", closed(1e-5, 0.05), s.dt);
  if (const SNode* st = n.find("settle")) {
    settle_written_ = true;
    if (st->is_map()) {
      // {max, tip_speed, network_rate, hold}: settle until rest, capped at max
      if (open_map(*st, "time.settle", {"max", "tip_speed", "network_rate", "hold"})) {
        if (const SNode* v = st->find("max")) number(*v, "time.settle.max", closed(0, 600), s.settle);
        else s.settle = 5.0;
        if (const SNode* v = st->find("tip_speed"))
          number(*v, "time.settle.tip_speed", left_open(0, 1), s.settle_rest.tip_speed);
        if (const SNode* v = st->find("network_rate"))
          number(*v, "time.settle.network_rate", left_open(0, 1), s.settle_rest.network_rate);
        if (const SNode* v = st->find("hold")) number(*v, "time.settle.hold", closed(0, 60), s.settle_rest.hold);
      }
    } else {
      number(*st, "time.settle", closed(0, 600), s.settle);
    }
  }
  if (duration_ok_ && dt_ok_ && s.duration < s.dt) {  // not even one step
    error(dur->loc, "time.duration",
          "must be >= time.dt = " + shortest(s.dt) + " (got " + dur->text + ")");
    duration_ok_ = false;
  }
  // Bounds the step count (and so run time and memory) whatever the two values are.
  if (duration_ok_ && dt_ok_ && s.duration / s.dt > 1e8) {
    const SNode& at = dt ? *dt : *dur;
    error(at.loc, dt ? "time.dt" : "time.duration",
          "duration/dt must be <= 1e8 steps (got " + shortest(s.duration / s.dt) + ")");
  }
}

void Reader::robot(const SNode& n, RobotConfig& r) {
  if (!open_map(n, "robot", {"q0", "joint_damping", "q_min", "q_max", "gravity_compensation",
                             "gravity", "links", "wrist", "torque_limit", "speed_limit"}))
    return;
  if (const SNode* w = n.find("wrist")) {
    const int k = choice(*w, "robot.wrist", {"passive", "rigid"});
    if (k >= 0) r.wrist = static_cast<WristKind>(k);
  }
  const SNode* q0 = n.find("q0");
  const SNode* qmin = n.find("q_min");
  const SNode* qmax = n.find("q_max");
  bool q0_ok = true, qmin_ok = true, qmax_ok = true;
  if (q0) q0_ok = numbers(*q0, "robot.q0", 6, any_finite(), r.q0.data());
  if (qmin) qmin_ok = numbers(*qmin, "robot.q_min", 6, any_finite(), r.q_min.data());
  if (qmax) qmax_ok = numbers(*qmax, "robot.q_max", 6, any_finite(), r.q_max.data());
  if (const SNode* d = n.find("joint_damping"))
    numbers(*d, "robot.joint_damping", 6, at_least(0), r.joint_damping.data());
  if (const SNode* g = n.find("gravity_compensation"))
    number(*g, "robot.gravity_compensation", closed(0, 2), r.gravity_compensation);
  if (const SNode* g = n.find("gravity")) {
    Vec3 v;
    if (vec3(*g, "robot.gravity", any_finite(), v)) {
      if (v.norm() > 100)
        error(g->loc, "robot.gravity", "must have |g| <= 100 (got |g| = " + shortest(v.norm()) + ")");
      else
        r.gravity = v;
    }
  }
  if (const SNode* l = n.find("links")) links(*l, r);
  if (const SNode* v = n.find("torque_limit"))
    numbers(*v, "robot.torque_limit", 3, closed(0, 1e6), r.torque_limit.data());
  if (const SNode* v = n.find("speed_limit"))
    numbers(*v, "robot.speed_limit", 3, closed(0, 1e3), r.speed_limit.data());

  // Limits and start pose together; blame what the user wrote, not a default.
  if (!(qmin_ok && qmax_ok) || !(q0 || qmin || qmax)) return;
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string j = std::to_string(i + 1);
    if (!(r.q_min[i] < r.q_max[i])) {
      if (!qmin && !qmax) continue;  // both defaults: not the user's doing
      const bool at_max = qmax != nullptr;
      const SNode& at = at_max ? qmax->items[i] : qmin->items[i];
      error(at.loc, join(at_max ? "robot.q_max" : "robot.q_min", i),
            "q_min must be < q_max for joint " + j + " (q_min = " + shortest(r.q_min[i]) +
                ", q_max = " + shortest(r.q_max[i]) + ")");
      continue;
    }
    if (!q0_ok || (r.q0[i] >= r.q_min[i] && r.q0[i] <= r.q_max[i])) continue;
    if (q0) {
      error(q0->items[i].loc, join("robot.q0", i),
            "must be within [q_min, q_max] = [" + shortest(r.q_min[i]) + ", " + shortest(r.q_max[i]) +
                "] (got " + q0->items[i].text + ")");
    } else {
      const bool low = r.q0[i] < r.q_min[i];
      const SNode* lim = low ? qmin : qmax;
      if (!lim) continue;  // the default limit excludes the default q0
      error(lim->items[i].loc, join(lim == qmin ? "robot.q_min" : "robot.q_max", i),
            "excludes the default q0 of joint " + j + " (" + shortest(r.q0[i]) + ")");
    }
  }
}

void Reader::links(const SNode& n, RobotConfig& r) {
  if (!list_of(n, "robot.links", 6, "a list of 6 link maps")) return;
  for (std::size_t i = 0; i < 6; ++i) {
    const SNode& l = n.items[i];
    const std::string path = join("robot.links", i);
    if (!open_map(l, path, {"mass", "com", "inertia"})) continue;
    LinkParams& p = r.links[i];
    if (const SNode* m = l.find("mass")) number(*m, join(path, "mass"), left_open(0, 1000), p.mass);
    if (const SNode* c = l.find("com")) {
      Vec3 v;
      if (vec3(*c, join(path, "com"), any_finite(), v)) {
        if (v.norm() > 5)
          error(c->loc, join(path, "com"), "must have |com| <= 5 (got " + shortest(v.norm()) + ")");
        else
          p.com = v;
      }
    }
    if (const SNode* in = l.find("inertia")) vec3(*in, join(path, "inertia"), left_open(0, 1000), p.inertia);
  }
}

void Reader::instrument(const SNode& n, InstrumentConfig& ins) {
  if (!open_map(n, "instrument", {"length", "axis", "mass", "com_distance", "inertia", "radius"})) return;
  if (const SNode* r = n.find("radius")) number(*r, "instrument.radius", left_open(0, 0.1), ins.radius);
  const SNode* len = n.find("length");
  const SNode* cd = n.find("com_distance");
  bool len_ok = true, cd_ok = true;
  if (len) len_ok = number(*len, "instrument.length", closed(0.01, 2), ins.length);
  if (cd) cd_ok = number(*cd, "instrument.com_distance", at_least(0), ins.com_distance);
  if (const SNode* a = n.find("axis")) {
    Vec3 v;
    if (vec3(*a, "instrument.axis", any_finite(), v)) direction(*a, "instrument.axis", v, ins.axis);
  }
  if (const SNode* m = n.find("mass")) number(*m, "instrument.mass", closed(0, 100), ins.mass);
  if (const SNode* in = n.find("inertia")) vec3(*in, "instrument.inertia", closed(0, 100), ins.inertia);
  if (len_ok && cd_ok && ins.com_distance > ins.length) {
    if (cd)
      error(cd->loc, "instrument.com_distance",
            "must be <= instrument.length = " + shortest(ins.length) + " (got " + cd->text + ")");
    else if (len)
      error(len->loc, "instrument.length",
            "must be >= the default com_distance " + shortest(ins.com_distance) + " (got " +
                len->text + ")");
  }
}

void Reader::orifice(const SNode& n, const std::string& file, OrificeConfig& o) {
  // every kind's map of keys (or its keys, for a kind whose keys sit in this map), and
  // the types whose kind has each
  std::vector<const char*> keys{"type", "point", "axis"};
  std::vector<std::vector<std::string>> owners;
  const auto own = [&](const char* key, const char* type) {
    const auto at = std::find_if(keys.begin(), keys.end(), [&](const char* k) { return std::string_view(k) == key; });
    const std::size_t i = static_cast<std::size_t>(at - keys.begin());
    if (at == keys.end()) keys.push_back(key);
    if (owners.size() < keys.size()) owners.resize(keys.size());
    owners[i].emplace_back(type);
  };
  for (std::size_t t = 0; t < std::size(kOrificeNames); ++t) {
    const orifice::Kind& k = orifice::kind_of(static_cast<OrificeType>(t));
    if (*k.block()) own(k.block(), kOrificeNames[t]);
    else
      for (const ParamSpec& p : k.params()) own(p.key, kOrificeNames[t]);
  }
  if (!open_map(n, "orifice", keys)) return;
  bool type_ok = true;
  if (const SNode* t = n.find("type")) {
    const int k = choice(*t, "orifice.type", kOrificeNames);
    type_ok = k >= 0;
    // each type starts from its own documented defaults; the keys below refine them
    if (type_ok) o = orifice::default_config(static_cast<OrificeType>(k));
  }
  if (const SNode* p = n.find("point")) {
    Vec3 v;
    if (vec3(*p, "orifice.point", any_finite(), v)) {
      if (v.norm() > 5) error(p->loc, "orifice.point", "must have |point| <= 5 (got " + shortest(v.norm()) + ")");
      else o.point = v;
    }
  }
  if (const SNode* a = n.find("axis")) {
    Vec3 v;
    if (vec3(*a, "orifice.axis", any_finite(), v)) direction(*a, "orifice.axis", v, o.axis);
  }
  const orifice::Kind& kind = orifice::kind_of(o.type);
  const std::span<const ParamSpec> params = kind.params();
  if (*kind.block() == '\0') o.values = values_for(o.values, params);
  for (const SEntry& en : n.entries) {
    const auto at = std::find_if(keys.begin() + 3, keys.end(), [&](const char* k) { return en.key == k; });
    if (at == keys.end()) continue;  // type, point, axis, or unknown (reported)
    const std::vector<std::string>& types = owners[static_cast<std::size_t>(at - keys.begin())];
    const std::string path = join("orifice", en.key);
    if (type_ok && std::find(types.begin(), types.end(), to_string(o.type)) == types.end()) {
      std::string list;
      for (std::size_t i = 0; i < types.size(); ++i)
        list += (i == 0 ? "" : i + 1 == types.size() ? " and " : ", ") + ("'" + types[i] + "'");
      error(en.value.loc, path, std::string("only allowed with orifice type") + (types.size() > 1 ? "s " : " ") + list);
      continue;
    }
    // with a type that failed, the keys are still checked, against their first kind
    OrificeConfig scratch = orifice::default_config(orifice_type(types.front()));
    OrificeConfig& into = type_ok ? o : scratch;
    const orifice::Kind& k = orifice::kind_of(into.type);
    if (*k.block()) {
      param_map(en.value, path, k.params(), into.values, &into.records, &into.lists);
      if (en.value.is_map()) tet_mesh(en.value, path, k.params(), file, into);
      // keys that mean nothing with the values read (the network's damping under the
      // quasi-static solver) would silently do nothing: refused
      if (en.value.is_map())
        for (const SEntry& e : en.value.entries)
          if (param_index(k.params(), e.key) >= 0) {
            const orifice::Kind::KeyUse u = k.key_use(into, e.key);
            if (u.is != orifice::Kind::KeyUse::Is::refused) continue;
            error(e.value.loc, join(path, e.key),
                  u.why ? std::string(u.why)
                        : "does not apply with the other keys of " + path + " (see docs/scene-reference.md)");
          }
    } else {
      const int i = param_index(k.params(), en.key);
      into.values = values_for(into.values, k.params());
      param_value(en.value, path, k.params(), static_cast<std::size_t>(i), into.values, nullptr);
    }
  }
}

void Reader::tet_mesh(const SNode& block, const std::string& path, std::span<const ParamSpec> params,
                      const std::string& file, OrificeConfig& o) {
  for (const ParamSpec& p : params) {
    if (p.type != ParamType::tet_mesh) continue;
    const SNode* n = block.find(p.key);
    if (!n || !n->is_scalar() || n->text.empty()) continue;  // not written, or refused by read_param
    const std::string kp = join(path, p.key);
    if (!mesh_path(*n, kp, std::filesystem::path(file).parent_path(), o.mesh_file)) continue;
    o.mesh.reset();
    if (!meshes_) continue;
    try {
      o.mesh = meshes_->tissue(o.mesh_file);
    } catch (const std::exception& e) {
      error(n->loc, kp, std::string("cannot use the mesh: ") + e.what());
    }
  }
}

OrificeType Reader::orifice_type(const std::string& name) {
  for (std::size_t t = 0; t < std::size(kOrificeNames); ++t)
    if (name == kOrificeNames[t]) return static_cast<OrificeType>(t);
  return OrificeType::jacobian;
}

void Reader::kind_checks(const SNode& root, const Scene& s) {
  std::vector<KeyProblem> problems;
  orifice::kind_of(s.orifice.type).check(s, problems);
  sensor::check(s, problems);
  report(root, problems);
  target_checks(root, s);
}

void Reader::report(const SNode& root, const std::vector<KeyProblem>& problems) {
  for (const KeyProblem& p : problems) {
    const SNode* at = nullptr;
    std::string path = p.paths.empty() ? "" : p.paths.back();
    for (const std::string& q : p.paths)
      if ((at = at_path(root, q))) {
        path = q;
        break;
      }
    error(at ? at->loc : root.loc, p.report_as.empty() ? path : p.report_as, p.message);
  }
}

const SNode* Reader::at_path(const SNode& root, const std::string& dotted) {
  const SNode* n = &root;
  std::size_t from = 0;
  while (n && from <= dotted.size()) {
    const std::size_t dot = std::min(dotted.find('.', from), dotted.size());
    const std::string key = dotted.substr(from, dot - from);
    if (n->is_map()) {
      n = n->find(key);
    } else if (n->is_sequence() && !key.empty() && key.find_first_not_of("0123456789") == std::string::npos &&
               key.size() < 9) {
      const std::size_t i = std::stoul(key);
      n = i < n->items.size() ? &n->items[i] : nullptr;
    } else {
      n = nullptr;
    }
    from = dot + 1;
  }
  return n;
}

void Reader::campaign(const SNode& n, Scene& s) {
  const std::string path = "campaign";
  CampaignConfig& c = s.campaign;
  if (!open_map(n, path, {"trials_per_controller", "controllers", "distance", "start_box"})) return;
  c.enabled = true;
  if (const SNode* v = n.find("trials_per_controller")) {
    double k = 0;
    if (number(*v, join(path, "trials_per_controller"), closed(1, 10000), k)) {
      if (k != std::floor(k)) error(v->loc, join(path, "trials_per_controller"), "must be an integer (got " + v->text + ")");
      else c.trials_per_controller = static_cast<int>(k);
    }
  }
  if (const SNode* v = n.find("controllers")) {
    if (!v->is_sequence() || v->items.empty()) {
      error(v->loc, join(path, "controllers"), "expected a non-empty list of controller types, got " + describe(*v));
    } else {
      c.controllers.clear();
      for (std::size_t i = 0; i < v->items.size(); ++i) {
        const int k = choice(v->items[i], join(join(path, "controllers"), i), kControllerNames);
        if (k < 0) continue;
        const auto t = static_cast<ControllerType>(k);
        if (t == ControllerType::external) {
          error(v->items[i].loc, join(join(path, "controllers"), i),
                "a campaign runs the built-in laws; an external controller is driven from Python "
                "(keyhole.run_trial), one trial at a time");
          continue;
        }
        if (std::find(c.controllers.begin(), c.controllers.end(), t) != c.controllers.end())
          error(v->items[i].loc, join(join(path, "controllers"), i), "listed twice");
        else
          c.controllers.push_back(t);
      }
    }
  }
  if (const SNode* v = n.find("distance")) number(*v, join(path, "distance"), left_open(0, 0.2), c.distance);
  if (const SNode* v = n.find("start_box")) vec3(*v, join(path, "start_box"), closed(0, 0.1), c.start_box);
}

}  // namespace keyhole::scene_detail
