// The drives' limits (robot.torque_limit, speed_limit) and the PI's anti-windup, on
// fig08's tip trial (the jacobian plant): limits that never bind change nothing, the
// torque never passes its limit, a speed-limited joint stays near its limit, and the
// clamped integral overshoots less than one left to wind up.
#include <gtest/gtest.h>

#include <cmath>

#include "io/scene_file.hpp"
#include "paper_util.hpp"
#include "sim/trial.hpp"

namespace keyhole {
namespace {

using testing::scene_path;

sim::TrialResult tip(const std::vector<std::string>& extra) {
  std::vector<std::string> sets = {"time.duration=12", "output.log_dt=0.002"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  const Scene s = load_scene(scene_path("scenes/paper/fig08.yaml"), sets);
  return sim::run_trial(sim::build_model(s), s.trials[1]);
}

TEST(Limits, LimitsThatNeverBindChangeNothing) {
  const sim::TrialResult free = tip({});
  const sim::TrialResult loose = tip({"robot.torque_limit=[1000, 1000, 1000]", "robot.speed_limit=[100, 100, 100]"});
  ASSERT_EQ(free.log.size(), loose.log.size());
  for (std::size_t i = 0; i < free.log.size(); ++i) ASSERT_EQ(free.log[i].T, loose.log[i].T);
  EXPECT_FALSE(free.limited);
  EXPECT_TRUE(loose.limited);
  EXPECT_EQ(loose.time_saturated, 0.0);
}

TEST(Limits, TheTorqueNeverPassesItsLimit) {
  // joint 3 asks for up to 0.38 N m in this move; its drive gives 0.1
  const sim::TrialResult r = tip({"robot.torque_limit=[5, 20, 0.1]"});
  double peak = 0.0;
  for (const sim::Sample& s : r.log) peak = std::max(peak, std::abs(s.tau[2]));
  EXPECT_LE(peak, 0.1 + 1e-12);
  EXPECT_GT(peak, 0.1 - 1e-9);  // it did saturate
  EXPECT_GT(r.time_saturated, 0.1);
  EXPECT_NE(r.status, sim::Status::diverged);
}

TEST(Limits, ASpeedLimitedJointStaysNearItsLimit) {
  // joint 3 turns at up to 0.052 rad/s in this move: limited to 0.02, the move is slower
  const sim::TrialResult free = tip({});
  const sim::TrialResult r = tip({"robot.speed_limit=[0, 0, 0.02]"});
  double fastest = 0.0;
  for (std::size_t i = 1; i < r.log.size(); ++i)
    fastest = std::max(fastest, std::abs(r.log[i].q[2] - r.log[i - 1].q[2]) / (r.log[i].t - r.log[i - 1].t));
  EXPECT_LT(fastest, 0.02 * 1.10);  // the drive stops pushing at the limit; inertia carries a little
  EXPECT_GT(fastest, 0.02 * 0.9);
  EXPECT_GT(r.time_saturated, 0.0);
  ASSERT_TRUE(free.metrics.convergence_time && r.metrics.convergence_time);
  EXPECT_GT(*r.metrics.convergence_time, *free.metrics.convergence_time);
}

TEST(Limits, ClampingTheIntegralOvershootsLessThanWindup) {
  // joint 1's drive nearly off (1 mN m): saturated for the first ~0.5 s of the move.
  // Without anti-windup the integral grows through that phase and must unwind past
  // the target (overshoot 1.77 mm against 1.18 mm clamped, measured)
  const sim::TrialResult clamped = tip({"robot.torque_limit=[0.001, 20, 1]"});
  const sim::TrialResult windup = tip({"robot.torque_limit=[0.001, 20, 1]", "controller.anti_windup=false"});
  EXPECT_GT(windup.time_saturated, 0.3);
  EXPECT_GT(clamped.time_saturated, 0.3);
  EXPECT_EQ(clamped.status, sim::Status::converged);
  EXPECT_LT(clamped.metrics.overshoot, 0.8 * windup.metrics.overshoot)
      << "clamped " << clamped.metrics.overshoot << " m, windup " << windup.metrics.overshoot << " m";
}

}  // namespace
}  // namespace keyhole
