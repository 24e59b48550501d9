// network_step writes its tangent blocks out entry by entry (its hottest loop); they
// must be the blocks of the reference matrix expressions (spring_tangent and the
// contact block, orifice/network_detail.hpp) at the step's starting state.
#include <gtest/gtest.h>

#include <cmath>

#include "orifice/network_detail.hpp"
#include "orifice/orifice.hpp"
#include "orifice/network.hpp"

namespace keyhole::testing {
namespace {

// the network kind's own model and state (orifice/network.hpp)
[[maybe_unused]] const orifice::NetworkModel& net(const orifice::OrificeModel& m) { return orifice::network_of(m); }
[[maybe_unused]] orifice::NetworkState& net(orifice::OrificeState& s) { return orifice::network_of(s); }
[[maybe_unused]] const orifice::NetworkState& net(const orifice::OrificeState& s) { return orifice::network_of(s); }


// What the comparison reached: the branches of the spring block it went through.
struct Coverage {
  int steps = 0, springs = 0, plateau = 0, tensed = 0, sheared = 0, creeping = 0, contacts = 0;
};

// Steps the network with the shaft swept sideways through the channel (contacts made
// and lost, walls compressed onto the plateau, creep arms loaded) and, every few
// steps, compares the blocks the step wrote with the reference ones at the state it
// started from.
Coverage compare_tangents(OrificeType type, double sweep) {
  const orifice::OrificeModel m = orifice::build_orifice(orifice::default_config(type));
  orifice::OrificeState st = orifice::initial_state(m);
  const double dt = 1e-3, a = orifice::detail::arm_factor_of(net(m), dt);
  orifice::Shaft sh;
  sh.W = m.entry - 0.2 * m.axis;
  sh.u = m.axis;
  Coverage c;
  for (int k = 0; k < 1500; ++k) {
    orifice::Shaft s = sh;
    s.W += Vec3(sweep * std::sin(0.004 * k), 0.5 * sweep * std::sin(0.0025 * k), 0.0);
    s.v_W = Vec3(0.004 * sweep * std::cos(0.004 * k), 0.00125 * sweep * std::cos(0.0025 * k), 0.0) / dt;
    if (k % 10 != 0) {
      orifice::step(m, st, s, dt);
      continue;
    }
    const orifice::OrificeState before = st;
    orifice::step(m, st, s, dt);
    ++c.steps;
    for (std::size_t j = 0; j < net(m).springs.size(); ++j) {
      Mat3 B;
      bool plat = false;
      EXPECT_TRUE(orifice::detail::reference_spring_block(net(m), net(before), j, a, B, plat)) << j;
      // the same operations up to the order of a few products (u = d / |d| against
      // d * (1 / |d|), c u_x u_x against c (u_x u_x)): a few roundings of each entry
      EXPECT_LE((net(st).t_spring[j] - B).norm(), 1e-14 * B.norm()) << to_string(type) << " step " << k << " spring " << j;
      EXPECT_EQ(net(st).t_spring[j], net(st).t_spring[j].transpose()) << j;
      EXPECT_EQ(bool(net(st).t_plateau[j]), plat) << j;
      ++c.springs;
      c.plateau += plat;
      c.tensed += net(st).t_tension[j] > 0.0;
      c.sheared += net(m).springs[j].shear > 0.0;
      c.creeping += net(before).q_spring[j] != 0.0;
    }
    orifice::OrificeState probe = before;
    std::fill(net(probe).touching.begin(), net(probe).touching.end(), 1);
    for (std::size_t w = 0; w < net(m).wall.size(); ++w) {
      Mat3 B;
      Vec3 n;
      if (!orifice::detail::reference_contact_block(net(m), net(probe), s, w, B, n)) {
        EXPECT_EQ(net(st).t_contact[w], Mat3::Zero()) << w;
        continue;
      }
      // not always the same bits: Eigen folds the stiffness into the outer product,
      // (k n_x) n_z where the step takes k (n_x n_z), and kc - kf cancels to 0 or to
      // that rounding
      EXPECT_LE((net(st).t_contact[w] - B).norm(), 1e-14 * B.norm())
          << to_string(type) << " step " << k << " wall node " << w;
      EXPECT_EQ(net(st).t_contact[w], net(st).t_contact[w].transpose()) << w;
      EXPECT_EQ(net(st).t_normal[w], n) << w;
      ++c.contacts;
    }
  }
  std::printf("%s: %d steps compared, %d spring blocks (%d on the plateau, %d tensed, %d sheared, %d creeping), "
              "%d contacts\n",
              to_string(type), c.steps, c.springs, c.plateau, c.tensed, c.sheared, c.creeping, c.contacts);
  return c;
}

TEST(Tangent, FoamStepWritesOutTheReferenceBlocks) {
  const Coverage c = compare_tangents(OrificeType::foam, 0.006);
  EXPECT_GT(c.plateau, 0);
  EXPECT_GT(c.tensed, 0);
  EXPECT_GT(c.sheared, 0);
  EXPECT_GT(c.creeping, 0);
  EXPECT_GT(c.contacts, 0);
}

TEST(Tangent, RectalStepWritesOutTheReferenceBlocks) {
  const Coverage c = compare_tangents(OrificeType::rectal, 0.006);
  EXPECT_GT(c.tensed, 0);
  EXPECT_GT(c.sheared, 0);
  EXPECT_GT(c.creeping, 0);
  EXPECT_GT(c.contacts, 0);
}

}  // namespace
}  // namespace keyhole::testing
