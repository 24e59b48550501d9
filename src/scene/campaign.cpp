// Campaign trials (paper §V): drawn from the scene's seed with a generator whose
// output is fixed by the C++ standard (std::mt19937_64), turned into doubles by hand
// because std::uniform_real_distribution differs between standard libraries.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "scene/scene.hpp"

namespace keyhole {

namespace {
double unit(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
}  // namespace

void expand_campaign(Scene& s) {
  const CampaignConfig& c = s.campaign;
  std::mt19937_64 g(s.seed);
  // the moves lie across the insertion axis, where the orifice matters
  const Vec3 a = s.orifice.axis.normalized();
  Vec3 up = Vec3::UnitZ();
  if (std::abs(a.dot(up)) > 0.95) up = Vec3::UnitX();
  const Vec3 e2 = (up - up.dot(a) * a).normalized();
  const Vec3 e1 = e2.cross(a);
  const int width = c.trials_per_controller > 100 ? 4 : 2;
  std::vector<Vec3> offsets, moves;
  for (int i = 0; i < c.trials_per_controller; ++i) {
    Vec3 o;
    for (int k = 0; k < 3; ++k) o[k] = c.start_box[k] * (2.0 * unit(g) - 1.0);
    const double phi = 2.0 * std::numbers::pi * unit(g);
    offsets.push_back(o);
    moves.push_back(c.distance * (std::cos(phi) * e1 + std::sin(phi) * e2));
  }
  for (std::size_t k = 0; k < c.controllers.size(); ++k) {
    const ControllerType type = c.controllers[k];
    for (int i = 0; i < c.trials_per_controller; ++i) {
      TrialConfig t;
      char name[64];
      std::snprintf(name, sizeof name, "%s_%0*d", to_string(type), width, i);
      t.name = name;
      t.delta_T = moves[i];
      t.start_offset = offsets[i];
      t.controller = s.controller;
      t.controller.type = type;
      t.target = s.target;
      t.campaign = CampaignSlot{static_cast<int>(k), i};
      s.trials.push_back(t);
    }
  }
}

}  // namespace keyhole
