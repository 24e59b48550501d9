// The fulcrum: a stiff soft constraint pulls the shaft's closest point to A, with
// lateral and axial damping.
#include <Eigen/Geometry>

#include "orifice/kinds.hpp"

namespace keyhole::orifice::detail {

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

}  // namespace keyhole::orifice::detail
