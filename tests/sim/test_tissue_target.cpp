// A tissue target: a material point of the rectal spring network, tied to its nearest
// nodes. It stays put while the probe holds still, and moves in the direction of the
// push, more for a harder push, when the probe presses the anterior wall; much less
// the farther it lies behind the wall.
#include <gtest/gtest.h>

#include <cstdio>

#include "io/scene_file.hpp"
#include "sim/target.hpp"
#include "sim/trial.hpp"
#include "target/target.hpp"

namespace keyhole::testing {
namespace {

// the rectal channel of scenes/orifices/rectal.yaml, the wrist law (open loop at the
// tip: the probe goes where it is sent, whatever the target does), a tissue target
// `depth` anterior (+z) of the tip
Scene rectal(double push, double depth, double duration = 3.0) {
  Scene s = parse_scene(R"(name: tissue_target
time: {duration: 3.0, dt: 0.001, settle: 3.0}
orifice: {type: rectal, point: [0.25, 0.17, -0.30]}
controller: {type: wrist, J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]}
target: {type: tissue, nodes: 4}
trials:
  - {name: t, delta_T: [0, 0, 0]}
)", "tissue_target.yaml");
  s.duration = duration;
  s.trials[0].delta_T = Vec3(0, 0, push);
  target::set(s.trials[0].target, "point", Vec3(Vec3(0, -0.01, depth) - s.trials[0].delta_T));  // the point stays where it is
  return s;
}

struct Moved {
  Vec3 target = Vec3::Zero();  // m, the target's displacement at the end
  Vec3 tip = Vec3::Zero();     // m, the tip's
  double max_still = 0.0;      // m, the largest target displacement seen
};

Moved run(const Scene& s) {
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
  EXPECT_NE(r.status, sim::Status::diverged) << r.stop_reason;
  Moved out;
  const auto& a = r.log.front();
  const auto& b = r.log.back();
  out.target = b.X - a.X;
  out.tip = b.T - a.T;
  for (const auto& row : r.log) out.max_still = std::max(out.max_still, (row.X - a.X).norm());
  return out;
}

TEST(TissueTarget, ANodeCountMeansNothingInElements) {
  // in finite elements the point's tetrahedron carries it: `nodes` is refused there
  const std::string scene = "time: {duration: 1.0, dt: 0.001}\n"
                            "orifice: {type: fem, point: [0.25, 0.20, -0.30], fem: {element_size: 0.01}}\n"
                            "target: {type: tissue, nodes: 4}\n"
                            "trials: [{name: t, delta_T: [0, 0, 0]}]\n";
  try {
    (void)parse_scene(scene, "fem_target.yaml");
    ADD_FAILURE() << "a node count beside a fem orifice was accepted";
  } catch (const SceneError& e) {
    const std::string d = format_diagnostics(e.diagnostics());
    EXPECT_NE(d.find("fem_target.yaml:3:"), std::string::npos) << d;
    EXPECT_NE(d.find("target.nodes: applies to a spring network only"), std::string::npos) << d;
  }
  std::string without = scene;
  without.replace(without.find(", nodes: 4"), 10, "");
  EXPECT_NO_THROW((void)parse_scene(without, "fem_target.yaml"));
}

TEST(TissueTarget, TiedToItsNearestNodesByInverseDistance) {
  const std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 2, 0), Vec3(5, 5, 5)};
  const target::TissuePoint p(x, Vec3(0.5, 0, 0), 2);
  ASSERT_EQ(p.count(), 2);
  EXPECT_DOUBLE_EQ(p.weight(0), 0.5);
  // moving the two nearest nodes by u moves the point by u; the others do nothing
  std::vector<Vec3> y = x;
  y[0] += Vec3(0, 0, 1);
  y[1] += Vec3(0, 0, 1);
  y[3] += Vec3(9, 9, 9);
  EXPECT_NEAR((p.displacement(y) - Vec3(0, 0, 1)).norm(), 0.0, 1e-15);
  // on a node it follows that node alone
  const target::TissuePoint q(x, x[2], 3);
  y[2] += Vec3(0.1, 0, 0);
  EXPECT_NEAR((q.displacement(y) - Vec3(0.1, 0, 0)).norm(), 0.0, 1e-15);
}

TEST(TissueTarget, StaysPutWithoutAPush) {
  // The probe held where it settled: only the trial's gains taking over from the
  // settling hold move the tip (some 20 um), and the target moves less than that.
  const Moved m = run(rectal(0.0, 0.02));
  std::printf("no push: tip %.3g um, the target at most %.3g um\n", 1e6 * m.tip.norm(), 1e6 * m.max_still);
  EXPECT_LT(m.max_still, 1e-5);
  EXPECT_LT(m.max_still, m.tip.norm());
}

TEST(TissueTarget, MovesWithThePushAndLessFartherBehindTheWall) {
  // Sent anterior (+z), the probe closes the 1 mm between it and the rectal wall, then
  // presses it: the target behind the wall moves the same way, by less than the tip,
  // more for a harder push, and much less 35 mm deep than 20 mm deep.
  const Moved a = run(rectal(0.012, 0.02)), b = run(rectal(0.024, 0.02)), deep = run(rectal(0.024, 0.035));
  std::printf("push: tip +%.3f mm -> target +%.3f mm (%.3f of it); tip +%.3f mm -> target +%.3f mm (%.3f); "
              "35 mm deep: +%.3f mm (%.3f)\n",
              1e3 * a.tip.z(), 1e3 * a.target.z(), a.target.z() / a.tip.z(), 1e3 * b.tip.z(), 1e3 * b.target.z(),
              b.target.z() / b.tip.z(), 1e3 * deep.target.z(), deep.target.z() / deep.tip.z());
  for (const Moved* m : {&a, &b, &deep}) {
    ASSERT_GT(m->tip.z(), 2e-3);
    EXPECT_GT(m->target.z(), 0.0);
    EXPECT_GT(m->target.z(), 2.0 * std::max(std::abs(m->target.x()), std::abs(m->target.y())));
    EXPECT_LT(m->target.z(), m->tip.z());
  }
  EXPECT_GT(b.tip.z(), a.tip.z());
  EXPECT_GT(b.target.z(), a.target.z());
  // more of the push reaches it as the wall is pressed harder
  EXPECT_GT(b.target.z() / b.tip.z(), a.target.z() / a.tip.z());
  // (the softer the tissue anteriorly, the more reaches 35 mm: 17 % of the 20 mm
  // point's motion with the prostate's 24.8 kPa, 8 % with 60 kPa)
  EXPECT_LT(deep.target.z(), 0.25 * b.target.z());
}

}  // namespace
}  // namespace keyhole::testing
