// The orifice stage: picks the kind, builds the model, and forwards to the kind.
#include "orifice/orifice.hpp"

#include "orifice/kinds.hpp"

namespace keyhole::orifice {

const Kind& kind_of(OrificeType type) {
  switch (type) {
    case OrificeType::jacobian: return detail::jacobian_kind();
    case OrificeType::fulcrum: return detail::fulcrum_kind();
    case OrificeType::foam:
    case OrificeType::rectal: return detail::network_kind();
  }
  return detail::jacobian_kind();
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
