// The orifice stage: picks the kind, builds the model, and forwards to the kind.
#include "orifice/orifice.hpp"

#include <stdexcept>
#include <string>

#include "orifice/kinds.hpp"

namespace keyhole::orifice {

const Kind& kind_of(OrificeType type) {
  switch (type) {
#define KEYHOLE_ORIFICE(id, name, kind) \
  case OrificeType::id: return detail::kind();
#include "scene/orifices.def"
#undef KEYHOLE_ORIFICE
  }
  return detail::jacobian_kind();
}

OrificeConfig default_config(OrificeType type) {
  OrificeConfig c;
  c.type = type;
  c.axis = Vec3(0, 1, 0);
  const Kind& k = kind_of(type);
  c.values = param_defaults(k.params());
  c.lists = empty_lists(k.params());
  k.preset(type, c);
  return c;
}

ParamValues values_of(const OrificeConfig& c) { return values_for(c.values, kind_of(c.type).params()); }

double number(const OrificeConfig& c, std::string_view key) {
  return param_number(values_of(c), kind_of(c.type).params(), key);
}

void set(OrificeConfig& c, std::string_view key, double v) {
  c.values = values_of(c);
  set_param(c.values, kind_of(c.type).params(), key, v);
}

void set(OrificeConfig& c, std::string_view key, const Mat3& m) {
  c.values = values_of(c);
  set_param(c.values, kind_of(c.type).params(), key, m);
}

const std::vector<double>& list(const OrificeConfig& c, std::string_view key) {
  static const std::vector<double> kNone;
  const int i = list_index(kind_of(c.type).params(), key);
  return i >= 0 && static_cast<std::size_t>(i) < c.lists.size() ? c.lists[std::size_t(i)] : kNone;
}

void set_list(OrificeConfig& c, std::string_view key, const std::vector<double>& items) {
  const int i = list_index(kind_of(c.type).params(), key);
  if (i < 0) throw std::invalid_argument("orifice type '" + std::string(to_string(c.type)) + "' has no list '" + std::string(key) + "'");
  if (c.lists.size() <= static_cast<std::size_t>(i)) c.lists.resize(empty_lists(kind_of(c.type).params()).size());
  c.lists[std::size_t(i)] = items;
}

namespace {
std::span<const ParamSpec> record_fields(const OrificeConfig& c) {
  for (const ParamSpec& p : kind_of(c.type).params())
    if (p.type == ParamType::records) return p.field_list();
  throw std::invalid_argument(std::string("orifice type '") + to_string(c.type) + "' has no list of maps");
}
}  // namespace

double record_number(const OrificeConfig& c, std::size_t i, std::string_view key) {
  const auto f = record_fields(c);
  return param_number(values_for(c.records.at(i), f), f, key);
}

void set_record(OrificeConfig& c, std::size_t i, std::string_view key, double v) {
  const auto f = record_fields(c);
  ParamValues& r = c.records.at(i);
  r = values_for(r, f);
  set_param(r, f, key, v);
}

Mat3 plant_jacobian(const OrificeConfig& c) {
  return c.type == OrificeType::jacobian ? param_matrix(values_of(c), kind_of(c.type).params(), "jacobian")
                                         : paper_jacobian();
}

OrificeModel build_orifice(const OrificeConfig& cfg) {
  OrificeModel m;
  m.type = cfg.type;
  m.kind = &kind_of(cfg.type);
  m.entry = cfg.point;
  m.axis = cfg.axis.normalized();
  m.kind->build(cfg, m);
  return m;
}

OrificeState initial_state(const OrificeModel& m) {
  OrificeState s;
  m.kind->init(m, s);
  return s;
}

bool OrificeModel::has_nodes() const { return kind->has_nodes(); }

std::span<const Vec3> rest_nodes(const OrificeModel& m) { return m.kind->rest_nodes(m); }
std::span<const Vec3> nodes(const OrificeModel& m, const OrificeState& s) { return m.kind->nodes(s); }

Vec3 tip(const OrificeModel& m, const OrificeState& s, const Vec3& W, const Vec3& shaft_tip) {
  return m.kind->tip(m, s, W, shaft_tip);
}

void start(const OrificeModel& m, OrificeState& s, const Vec3& W, const Vec3& T) { m.kind->start(m, s, W, T); }

bool fits(const OrificeModel& m, const OrificeState& s) { return m.kind->fits(m, s); }

Wireframe wireframe(const OrificeModel& m) {
  Wireframe w;
  m.kind->wireframe(m, w);
  return w;
}

Load step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt) {
  return m.kind->step(m, s, shaft, dt);
}

void relax(const OrificeModel& m, OrificeState& s, const Shaft& shaft) { m.kind->relax(m, s, shaft); }
bool locate(const OrificeModel& m, std::span<const Vec3> x, const Vec3& p, std::array<int, 4>& nodes,
            std::array<double, 4>& weights) {
  return m.kind->locate(m, x, p, nodes, weights);
}

double energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft) {
  return m.kind->energy(m, s, shaft);
}

Drawing drawing(const OrificeModel& m, const std::vector<Vec3>& nodes) {
  Drawing d;
  m.kind->drawing(m, nodes, d);
  return d;
}

}  // namespace keyhole::orifice
