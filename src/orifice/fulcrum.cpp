// The fulcrum: a stiff soft constraint pulls the shaft's closest point to A, with
// lateral and axial damping. Its keys: orifice.fulcrum.
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "orifice/kinds.hpp"

namespace keyhole::orifice::detail {

namespace {

struct Model {
  Vec3 A;                                // m
  double stiffness, damping, axial_damping;  // N/m, N s/m, N s/m
  Vec3 axis;                             // the ring's normal (drawing)
};

Load fulcrum_step(const Model& m, const Shaft& sh) {
  Load load;
  // closest point of the shaft's line to A
  const double s = sh.u.dot(m.A - sh.W);
  const Vec3 p = sh.W + s * sh.u;
  const Vec3 e = p - m.A;
  const Vec3 e_lat = e - sh.u.dot(e) * sh.u;
  const Vec3 v = sh.velocity(p);
  const double va = sh.u.dot(v);
  const Vec3 F = -m.stiffness * e_lat - m.damping * (v - va * sh.u) -
                 m.axial_damping * va * sh.u;
  load.F = F;
  load.M_W = (p - sh.W).cross(F);
  load.contacts = 1;
  return load;
}

double fulcrum_energy(const Model& m, const Shaft& sh) {
  const Vec3 p = sh.W + sh.u.dot(m.A - sh.W) * sh.u;
  const Vec3 d = p - m.A;
  const Vec3 lat = d - sh.u.dot(d) * sh.u;
  return 0.5 * m.stiffness * lat.squaredNorm();
}

// a marker at A and a ring around the channel axis there
void fulcrum_drawing(const Model& m, Drawing& d) {
  const Vec3 u = m.axis.unitOrthogonal(), w = m.axis.cross(u);
  constexpr int n = 32;
  constexpr double r = 0.022;
  for (int k = 0; k < n; ++k) {
    const double a0 = 2 * std::numbers::pi * k / n, a1 = 2 * std::numbers::pi * (k + 1) / n;
    d.segments.push_back(DrawSegment{m.A + r * (std::cos(a0) * u + std::sin(a0) * w),
                                     m.A + r * (std::cos(a1) * u + std::sin(a1) * w), 0.0, false});
  }
  d.points.push_back(DrawPoint{m.A, 0.004});
}

// orifice.fulcrum
constexpr ParamSpec kKeys[] = {
    {"stiffness", ParamType::number, "N/m", 0, 1e6, true, {5000.0},
     "pulls the shaft's closest point to A, across the shaft"},
    {"damping", ParamType::number, "N s/m", 0, 1e4, false, {20.0}, "damping across the shaft"},
    {"axial_damping", ParamType::number, "N s/m", 0, 1e4, false, {5.0}, "damping of sliding along the shaft"},
};

const Model& own(const OrificeModel& m) { return own_as<Model>(m.own); }

class FulcrumKind final : public Kind {
 public:
  const char* block() const override { return "fulcrum"; }
  std::span<const ParamSpec> params() const override { return kKeys; }
  const char* summary() const override { return "a fixed insertion point A, held by a stiff soft constraint on the shaft"; }
  // A 0.10 m from the tip: the lever of eq. 7 gives J = diag(-0.5, 1, -0.5)
  void preset(OrificeType, OrificeConfig& c) const override { c.point = Vec3(0.25, 0.20, -0.30); }
  void build(const OrificeConfig& cfg, OrificeModel& m) const override {
    const ParamValues v = values_of(cfg);
    m.own = Model{cfg.point, param_number(v, kKeys, "stiffness"), param_number(v, kKeys, "damping"),
                  param_number(v, kKeys, "axial_damping"), m.axis};
  }
  void init(const OrificeModel&, OrificeState&) const override {}  // no state
  bool fits(const OrificeModel&, const OrificeState& s) const override { return !s.own.has_value(); }
  Load step(const OrificeModel& m, OrificeState&, const Shaft& sh, double) const override {
    return fulcrum_step(own(m), sh);
  }
  void relax(const OrificeModel&, OrificeState&, const Shaft&) const override {}  // no state
  double energy(const OrificeModel& m, const OrificeState&, const Shaft& sh) const override {
    return fulcrum_energy(own(m), sh);
  }
  void drawing(const OrificeModel& m, const std::vector<Vec3>&, Drawing& d) const override {
    fulcrum_drawing(own(m), d);
  }
  bool holds_wrist() const override { return false; }
};

}  // namespace

const Kind& fulcrum_kind() {
  static const FulcrumKind kind;
  return kind;
}

}  // namespace keyhole::orifice::detail
