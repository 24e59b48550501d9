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
  const std::size_t nodes = m.rest.size(), walls = m.wall.size();
  s.x = m.rest;
  s.q_spring.assign(m.springs.size(), 0.0);
  s.q_shear.assign(m.springs.size(), Vec3::Zero());
  s.q_anchor.assign(m.anchors.size(), Vec3::Zero());
  s.touching.assign(walls, 0);
  s.stuck.assign(walls, 0);
  s.stick.assign(walls, Vec3::Zero());
  s.t_spring.assign(m.springs.size(), Mat3::Zero());
  s.t_contact.assign(walls, Mat3::Zero());
  s.t_plateau.assign(m.springs.size(), 0);
  s.t_normal.assign(walls, Vec3::Zero());
  s.t_dir.assign(m.springs.size(), Vec3::Zero());
  s.t_len.assign(m.springs.size(), 0.0);
  s.t_inv.assign(m.springs.size(), 0.0);
  s.t_tension.assign(m.springs.size(), 0.0);
  s.t_axial.assign(m.springs.size(), 0.0);
  s.m_touch.assign(walls, 0);
  s.m_normal.assign(walls, Vec3::Zero());
  s.force.assign(nodes, Vec3::Zero());
  s.band.assign(3 * nodes * static_cast<std::size_t>(m.band + 1), 0.0);
  s.rhs.assign(3 * nodes, 0.0);
  for (auto* v : {&s.cg_r, &s.cg_z, &s.cg_p, &s.cg_q, &s.cg_y, &s.inv_diag}) v->assign(3 * nodes, 0.0);
  s.rank_v.assign(9 * nodes, 0.0);  // three vectors
  return s;
}

Load step(const OrificeModel& m, OrificeState& s, const Shaft& shaft, double dt) {
  return m.kind->step(m, s, shaft, dt);
}

void relax(const OrificeModel& m, OrificeState& s, const Shaft& shaft) { m.kind->relax(m, s, shaft); }

double energy(const OrificeModel& m, const OrificeState& s, const Shaft& shaft) {
  return m.kind->energy(m, s, shaft);
}

Drawing drawing(const OrificeModel& m, const std::vector<Vec3>& nodes) {
  Drawing d;
  m.kind->drawing(m, nodes, d);
  return d;
}

}  // namespace keyhole::orifice
