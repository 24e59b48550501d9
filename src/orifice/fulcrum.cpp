// The fulcrum: a stiff soft constraint pulls the shaft's closest point to A, with
// lateral and axial damping.
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "orifice/kinds.hpp"

namespace keyhole::orifice::detail {

namespace {

Load fulcrum_step(const OrificeModel& m, const Shaft& sh) {
  Load load;
  // closest point of the shaft's line to A
  const double s = sh.u.dot(m.A - sh.W);
  const Vec3 p = sh.W + s * sh.u;
  const Vec3 e = p - m.A;
  const Vec3 e_lat = e - sh.u.dot(e) * sh.u;
  const Vec3 v = sh.velocity(p);
  const double va = sh.u.dot(v);
  const Vec3 F = -m.fulcrum.stiffness * e_lat - m.fulcrum.damping * (v - va * sh.u) -
                 m.fulcrum.axial_damping * va * sh.u;
  load.F = F;
  load.M_W = (p - sh.W).cross(F);
  load.contacts = 1;
  return load;
}

double fulcrum_energy(const OrificeModel& m, const Shaft& sh) {
  const Vec3 p = sh.W + sh.u.dot(m.A - sh.W) * sh.u;
  const Vec3 d = p - m.A;
  const Vec3 lat = d - sh.u.dot(d) * sh.u;
  return 0.5 * m.fulcrum.stiffness * lat.squaredNorm();
}

// a marker at A and a ring around the channel axis there
void fulcrum_drawing(const OrificeModel& m, Drawing& d) {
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

class FulcrumKind final : public Kind {
 public:
  void build(const OrificeConfig& cfg, OrificeModel& m) const override {
    m.A = cfg.point;
    m.fulcrum = cfg.fulcrum;
  }
  Load step(const OrificeModel& m, OrificeState&, const Shaft& sh, double) const override {
    return fulcrum_step(m, sh);
  }
  void relax(const OrificeModel&, OrificeState&, const Shaft&) const override {}  // no state
  double energy(const OrificeModel& m, const OrificeState&, const Shaft& sh) const override {
    return fulcrum_energy(m, sh);
  }
  void drawing(const OrificeModel& m, const std::vector<Vec3>&, Drawing& d) const override {
    fulcrum_drawing(m, d);
  }
  bool holds_wrist() const override { return false; }
};

}  // namespace

const Kind& fulcrum_kind() {
  static const FulcrumKind kind;
  return kind;
}

}  // namespace keyhole::orifice::detail
