// Scene parser: a full scene reads into the right fields, every kind of bad input
// gives one precise diagnostic (file, line, column, key path, message), and `--set`
// overrides splice in values that carry their own origin.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "control/estimator.hpp"
#include "io/scene_file.hpp"
#include "scene/scene.hpp"
#include "parse/tree.hpp"
#include "orifice/orifice.hpp"
#include "sensor/sensor.hpp"
#include "target/target.hpp"

namespace keyhole {
namespace {

// Every key of the format, with its unit and accepted range.
const char* const kFullScene = R"(name: fig07            # optional; [A-Za-z0-9_.-]+; default: the file's stem
seed: 7                # optional non-negative integer
time:                  # required
  duration: 12.5       # s, required, 0 < v <= 1e5
  dt: 0.002            # s, physics and control step, 1e-5 <= v <= 0.05; duration/dt <= 1e8
robot:                 # optional; unset keys keep the built-in robot
  q0: [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]          # rad, start pose, within [q_min, q_max]
  joint_damping: [1, 1, 0.5, 0.2, 0.1, 0.05]     # N m s/rad, each >= 0
  q_min: [-2, -2, -2, -2, -2, -2]                # rad, joint limits, finite
  q_max: [2, 2, 2, 2, 2, 2]                      # rad, q_min < q_max per joint
  gravity_compensation: 0.9                      # scale on the gravity model, [0, 2]
  gravity: [0, 0, -9.8]                          # m/s^2, robot frame, |g| <= 100
  links:               # exactly 6 maps (links 1..6); unset keys keep that link's default
    - {mass: 3.5, com: [0, 0.1, 0], inertia: [0.1, 0.2, 0.3]}  # kg (0, 1000]; m, |com| <= 5; kg m^2, each (0, 1000]
    - {}
    - {mass: 2}
    - {}
    - {}
    - {inertia: [0.01, 0.01, 0.01]}
instrument:            # optional
  length: 0.25         # m, |T - W|, [0.01, 2]
  axis: [0, 0, 2]      # shaft direction W->T in the link-6 frame, non-zero, normalised
  mass: 0.4            # kg, [0, 100]
  com_distance: 0.1    # m, from W along the axis, [0, length]
  inertia: [1e-3, 1e-3, 1e-4]  # kg m^2 about the COM, each [0, 100]
orifice:               # optional
  type: jacobian       # jacobian | fulcrum | foam | rectal (only jacobian in this build)
  jacobian: [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]  # T = T0 + J (W - W0); only with type jacobian
controller:            # optional; the default controller of every trial
  type: adaptive       # wrist | tip | adaptive
  kp: 50               # N/m, [0, 1e5]
  ki: 10               # N/(m s), [0, 1e5]
  kd: 25               # N s/m, damping of the impedance at W, [0, 1e5]
  J_hat0: [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]    # initial estimate of J, must be invertible
  broyden:
    alpha: 0.4         # eq. 12 gain, (0, 1]
    r_eps: 2.0e-4      # m, eq. 14 threshold, [0, 0.1]
    increment: accumulated   # consecutive | accumulated
metrics:               # optional
  tolerance: 1.0e-3    # m, (0, 1]
  divergence: 0.08     # m, (tolerance, 100]; default max(50 mm, 5 |dT|) per trial
output:                # optional
  log_dt: 0.02         # s, CSV sample period, [dt, duration]
  probe_dt: 0.5        # s, probe J every probe_dt (default off), [dt, duration], rounded to steps
  probe_hold: 0.8      # s, each probe hold (default 1), [0.01, 10], >= 10 dt
trials:                # required, at least one
  - name: wrist        # required, [A-Za-z0-9_-]+, unique in the scene
    delta_T: [0.01, 0, 0]    # m, required, commanded tip displacement, |dT| <= 0.2
    mode: adjust       # free | locked | adjust (default)
    controller:        # optional: overrides the scene's controller key by key
      type: wrist
      broyden: {alpha: 0.9}
  - name: tip
    delta_T: [0, -0.02, 0.005]
    controller: {type: tip, kp: 80, J_hat0: [[2, 0, 0], [0, 2, 0], [0, 0, 2]]}
  - name: hold
    delta_T: [0, 0, 0]
    mode: locked
)";

// The smallest valid scene; error tests below keep its shape so lines are easy to read.
const char* const kMinimal = R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0.01, 0, 0]
)";

std::vector<Diagnostic> errors_of(const std::string& text,
                                  const std::vector<std::string>& overrides = {}) {
  try {
    parse_scene(text, "s.yaml", overrides);
  } catch (const SceneError& e) {
    return e.diagnostics();
  }
  return {};
}

std::vector<Diagnostic> errors_of_file(const std::string& text, const std::string& file) {
  try {
    parse_scene(text, file);
  } catch (const SceneError& e) {
    return e.diagnostics();
  }
  return {};
}

std::string dump(const std::vector<Diagnostic>& ds) {
  std::string s;
  for (const Diagnostic& d : ds) s += "\n  " + d.str();
  return s;
}

struct Want {
  int line;
  int col;
  std::string path;
  std::string message;  // a substring of the message
  std::string file = "s.yaml";
};

::testing::AssertionResult matches(const Diagnostic& d, const Want& w) {
  if (d.loc.file == w.file && d.loc.line == w.line && d.loc.col == w.col && d.path == w.path &&
      d.message.find(w.message) != std::string::npos)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "got " << d.str() << "\nwant " << w.file << ":" << w.line << ":" << w.col << ": "
         << w.path << ": ..." << w.message << "...";
}

// Exactly one diagnostic, and it is the expected one.
::testing::AssertionResult one_error(const std::string& text, const Want& w,
                                     const std::vector<std::string>& overrides = {}) {
  const std::vector<Diagnostic> ds = errors_of(text, overrides);
  if (ds.size() != 1)
    return ::testing::AssertionFailure() << "expected 1 error, got " << ds.size() << dump(ds);
  return matches(ds[0], w);
}

// ---- valid scenes ---------------------------------------------------------------

TEST(SceneParse, FullSceneReadsEveryField) {
  const Scene s = parse_scene(kFullScene, "scenes/other.yaml");
  EXPECT_EQ(s.name, "fig07");  // name: wins over the file stem
  EXPECT_EQ(s.file, "scenes/other.yaml");
  EXPECT_EQ(s.seed, 7u);
  EXPECT_DOUBLE_EQ(s.duration, 12.5);
  EXPECT_DOUBLE_EQ(s.dt, 0.002);
  EXPECT_DOUBLE_EQ(s.log_dt, 0.02);
  EXPECT_DOUBLE_EQ(s.probe_dt, 0.5);
  EXPECT_DOUBLE_EQ(s.probe_hold, 0.8);

  EXPECT_DOUBLE_EQ(s.robot.q0[5], -0.6);
  EXPECT_DOUBLE_EQ(s.robot.joint_damping[2], 0.5);
  EXPECT_DOUBLE_EQ(s.robot.q_min[0], -2);
  EXPECT_DOUBLE_EQ(s.robot.q_max[4], 2);
  EXPECT_DOUBLE_EQ(s.robot.gravity_compensation, 0.9);
  EXPECT_TRUE(s.robot.gravity.isApprox(Vec3(0, 0, -9.8)));
  const Scene d = default_scene();
  EXPECT_DOUBLE_EQ(s.robot.links[0].mass, 3.5);
  EXPECT_TRUE(s.robot.links[0].com.isApprox(Vec3(0, 0.1, 0)));
  EXPECT_TRUE(s.robot.links[0].inertia.isApprox(Vec3(0.1, 0.2, 0.3)));
  EXPECT_DOUBLE_EQ(s.robot.links[2].mass, 2);
  EXPECT_EQ(s.robot.links[2].com, d.robot.links[2].com);  // unset: that link's default
  EXPECT_EQ(s.robot.links[1].inertia, d.robot.links[1].inertia);
  EXPECT_TRUE(s.robot.links[5].inertia.isApprox(Vec3(0.01, 0.01, 0.01)));
  EXPECT_DOUBLE_EQ(s.robot.links[5].mass, d.robot.links[5].mass);

  EXPECT_DOUBLE_EQ(s.instrument.length, 0.25);
  EXPECT_TRUE(s.instrument.axis.isApprox(Vec3(0, 0, 1)));  // normalised
  EXPECT_DOUBLE_EQ(s.instrument.mass, 0.4);
  EXPECT_DOUBLE_EQ(s.instrument.com_distance, 0.1);
  EXPECT_TRUE(s.instrument.inertia.isApprox(Vec3(1e-3, 1e-3, 1e-4)));

  const Mat3 flip = Vec3(-1, -1, 1).asDiagonal();
  EXPECT_EQ(s.orifice.type, OrificeType::jacobian);
  EXPECT_TRUE(orifice::plant_jacobian(s.orifice).isApprox(flip));

  EXPECT_EQ(s.controller.type, ControllerType::adaptive);
  EXPECT_DOUBLE_EQ(s.controller.kp, 50);
  EXPECT_DOUBLE_EQ(s.controller.ki, 10);
  EXPECT_DOUBLE_EQ(s.controller.kd, 25);
  EXPECT_TRUE(s.controller.J_hat0.isApprox(flip));
  EXPECT_DOUBLE_EQ(s.controller.broyden.alpha, 0.4);
  EXPECT_DOUBLE_EQ(s.controller.broyden.r_eps, 2e-4);
  EXPECT_EQ(s.controller.broyden.increment, Increment::accumulated);

  EXPECT_DOUBLE_EQ(s.metrics.tolerance, 1e-3);
  ASSERT_TRUE(s.metrics.divergence.has_value());
  EXPECT_DOUBLE_EQ(*s.metrics.divergence, 0.08);

  ASSERT_EQ(s.trials.size(), 3u);
  // Trial 0 overrides type and broyden.alpha only: the rest is the scene's controller.
  const TrialConfig& w = s.trials[0];
  EXPECT_EQ(w.name, "wrist");
  EXPECT_TRUE(w.delta_T.isApprox(Vec3(0.01, 0, 0)));
  EXPECT_EQ(w.mode, Mode::adjust);
  EXPECT_EQ(w.controller.type, ControllerType::wrist);
  EXPECT_DOUBLE_EQ(w.controller.kp, 50);
  EXPECT_DOUBLE_EQ(w.controller.ki, 10);
  EXPECT_DOUBLE_EQ(w.controller.kd, 25);
  EXPECT_TRUE(w.controller.J_hat0.isApprox(flip));
  EXPECT_DOUBLE_EQ(w.controller.broyden.alpha, 0.9);
  EXPECT_DOUBLE_EQ(w.controller.broyden.r_eps, 2e-4);
  EXPECT_EQ(w.controller.broyden.increment, Increment::accumulated);
  EXPECT_EQ(w.loc.file, "scenes/other.yaml");
  EXPECT_EQ(w.loc.line, 47);
  EXPECT_EQ(w.loc.col, 5);

  const TrialConfig& t = s.trials[1];
  EXPECT_EQ(t.controller.type, ControllerType::tip);
  EXPECT_DOUBLE_EQ(t.controller.kp, 80);
  EXPECT_DOUBLE_EQ(t.controller.ki, 10);
  EXPECT_TRUE(t.controller.J_hat0.isApprox(2 * Mat3::Identity()));
  EXPECT_DOUBLE_EQ(t.controller.broyden.alpha, 0.4);
  EXPECT_TRUE(t.delta_T.isApprox(Vec3(0, -0.02, 0.005)));

  const TrialConfig& h = s.trials[2];
  EXPECT_EQ(h.name, "hold");
  EXPECT_EQ(h.mode, Mode::locked);
  EXPECT_EQ(h.controller.type, ControllerType::adaptive);
  EXPECT_TRUE(h.controller.J_hat0.isApprox(flip));
}

TEST(SceneParse, MinimalSceneKeepsDefaults) {
  const Scene s = parse_scene(kMinimal, "scenes/fig07.yaml");
  const Scene d = default_scene();
  EXPECT_EQ(s.name, "fig07");  // the file's stem
  EXPECT_EQ(s.seed, d.seed);
  EXPECT_DOUBLE_EQ(s.duration, 1);
  EXPECT_DOUBLE_EQ(s.dt, d.dt);
  EXPECT_DOUBLE_EQ(s.log_dt, d.log_dt);
  EXPECT_EQ(s.robot.q0, d.robot.q0);
  EXPECT_EQ(s.robot.q_min, d.robot.q_min);
  EXPECT_EQ(s.robot.q_max, d.robot.q_max);
  EXPECT_EQ(s.robot.joint_damping, d.robot.joint_damping);
  EXPECT_EQ(s.robot.gravity, d.robot.gravity);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(s.robot.links[i].mass, d.robot.links[i].mass);
  EXPECT_EQ(s.instrument.axis, d.instrument.axis);
  EXPECT_DOUBLE_EQ(s.instrument.length, d.instrument.length);
  EXPECT_EQ(s.orifice.type, d.orifice.type);
  EXPECT_EQ(orifice::plant_jacobian(s.orifice), orifice::plant_jacobian(d.orifice));
  EXPECT_EQ(s.controller.type, d.controller.type);
  EXPECT_EQ(s.controller.J_hat0, d.controller.J_hat0);
  EXPECT_DOUBLE_EQ(s.controller.broyden.alpha, d.controller.broyden.alpha);
  EXPECT_DOUBLE_EQ(s.metrics.tolerance, d.metrics.tolerance);
  EXPECT_FALSE(s.metrics.divergence.has_value());
  ASSERT_EQ(s.trials.size(), 1u);
  EXPECT_EQ(s.trials[0].mode, Mode::adjust);
  EXPECT_EQ(s.trials[0].controller.kp, d.controller.kp);
}

TEST(SceneParse, UnwrittenLogPeriodFitsAShortRun) {
  const Scene s = parse_scene(R"(time: {duration: 0.005, dt: 0.001}
trials: [{name: a, delta_T: [0, 0, 0]}]
)", "s.yaml");
  EXPECT_DOUBLE_EQ(s.log_dt, 0.005);
}

TEST(SceneParse, NumbersInYamlSpellings) {
  const Scene s = parse_scene(R"(time: {duration: +1.5e1, dt: 1E-3}
seed: 18446744073709551615
trials: [{name: a, delta_T: [!!float 0.01, -0, .5e-2]}]
)", "s.yaml");
  EXPECT_DOUBLE_EQ(s.duration, 15);
  EXPECT_EQ(s.seed, 18446744073709551615u);
  EXPECT_TRUE(s.trials[0].delta_T.isApprox(Vec3(0.01, 0, 0.005)));
}

// ---- one error, exactly located ----------------------------------------------------

TEST(SceneErrors, UnknownTopLevelKey) {
  const std::string text = std::string(kMinimal) + "colour: red\n";
  EXPECT_TRUE(one_error(text, {6, 1, "colour", "unknown key 'colour' (valid keys: name, seed, time"}));
}

TEST(SceneErrors, UnknownNestedKeys) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  kpp: 3
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 3, "controller.kpp", "unknown key 'kpp' (valid keys: type, kp, ki, kd, J_hat0, broyden, estimator, anti_windup)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
    controller:
      broyden: {alpha: 0.5, beta: 2}
)", {7, 29, "trials.0.controller.broyden.beta", "unknown key 'beta'"}));
}

TEST(SceneErrors, WrongTypes) {
  EXPECT_TRUE(one_error(R"(time:
  duration: abc
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {2, 13, "time.duration", "expected a number, got 'abc'"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: {x: 1}
)", {5, 14, "trials.0.delta_T", "expected a list of 3 numbers, got a map"}));
  EXPECT_TRUE(one_error(R"(time: 3
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {1, 7, "time", "expected a map, got '3'"}));
  // `robot:` with nothing is null, not an empty map; both errors are reported.
  const auto ds = errors_of(R"(time:
  duration: 1
robot:
trials:
  - name: [a]
    delta_T: [0, 0, 0]
)");
  ASSERT_EQ(ds.size(), 2u) << dump(ds);
  EXPECT_TRUE(matches(ds[0], {3, 1, "robot", "expected a map, got null"}));
  EXPECT_TRUE(matches(ds[1], {5, 11, "trials.0.name", "expected a string, got a list"}));
  EXPECT_TRUE(one_error(R"(seed: 1.5
time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {1, 7, "seed", "expected a non-negative integer, got '1.5'"}));
  EXPECT_TRUE(one_error(R"(seed: -1
time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {1, 7, "seed", "must be >= 0 (got -1)"}));
}

TEST(SceneErrors, WrongListLength) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0]
)", {5, 14, "trials.0.delta_T", "expected a list of 3 numbers, got 2 items"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
robot:
  q0: [0, 0, 0]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 7, "robot.q0", "expected a list of 6 numbers, got 3 items"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
robot:
  links: [{}, {}]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 10, "robot.links", "expected a list of 6 link maps, got 2 items"}));
}

TEST(SceneErrors, WrongMatrixShape) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  J_hat0: [[1, 0, 0], [0, 1, 0]]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 11, "controller.J_hat0", "expected a 3x3 matrix (a list of 3 rows of 3 numbers)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
orifice:
  jacobian:
    - [1, 0, 0]
    - [0, 1]
    - [0, 0, 1]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {6, 7, "orifice.jacobian.1", "expected a 3x3 matrix (a list of 3 rows of 3 numbers)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  J_hat0: [[1, 0, 0], [0, 1, 0], [0, z, 1]]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 38, "controller.J_hat0.2.1", "expected a number, got 'z'"}));
}

TEST(SceneErrors, NonFinite) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, .nan, 0]
)", {5, 18, "trials.0.delta_T.1", "must be finite (got .nan)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: .inf
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {2, 13, "time.duration", "must be finite (got .inf)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  kp: -.Inf
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 7, "controller.kp", "must be finite"}));
}

TEST(SceneErrors, OutOfRange) {
  EXPECT_TRUE(one_error(R"(time:
  duration: -1
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {2, 13, "time.duration", "must be > 0 (got -1)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
  dt: 0.1
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {3, 7, "time.dt", "must be <= 0.05 (got 0.1)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0.3, 0, 0]
)", {5, 14, "trials.0.delta_T", "must have |delta_T| <= 0.2"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  broyden:
    alpha: 0
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 12, "controller.broyden.alpha", "must be > 0 (got 0)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
robot:
  joint_damping: [0, 0, -1, 0, 0, 0]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 25, "robot.joint_damping.2", "must be >= 0 (got -1)"}));
  // Cross-checks name the other key's value.
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
output:
  log_dt: 0.0001
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 11, "output.log_dt", "must be >= time.dt = 0.001"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
metrics:
  tolerance: 0.01
  divergence: 0.005
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 15, "metrics.divergence", "must be > metrics.tolerance = 0.01"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
instrument:
  length: 0.2
  com_distance: 0.3
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 17, "instrument.com_distance", "must be <= instrument.length = 0.2"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
robot:
  q0: [0, 0, 0, 5, 0, 0]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 17, "robot.q0.3", "must be within [q_min, q_max]"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
robot:
  q_min: [-2, -2, -2, -2, -2, -2]
  q_max: [2, 2, -3, 2, 2, 2]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 17, "robot.q_max.2", "q_min must be < q_max for joint 3"}));
  // Limits that exclude the default start pose blame the limit the user wrote.
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
robot:
  q_min: [-3, -3, -3, -3, -1, -3]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 27, "robot.q_min.4", "excludes the default q0 of joint 5"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
instrument:
  axis: [0, 0, 0]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 9, "instrument.axis", "must be a non-zero direction"}));
}

TEST(SceneErrors, ProbeKeys) {
  // probe_dt: off unless written, > 0, whole steps from dt up to the duration
  const Scene d = parse_scene("time: {duration: 1}\ntrials: [{name: a, delta_T: [0, 0, 0]}]\n", "d.yaml");
  EXPECT_EQ(d.probe_dt, 0.0);
  EXPECT_EQ(d.probe_hold, 1.0);
  const Scene p = parse_scene(
      "time: {duration: 1}\noutput: {probe_dt: 0.25, probe_hold: 0.5}\n"
      "trials: [{name: a, delta_T: [0, 0, 0]}]\n", "p.yaml");
  EXPECT_EQ(p.probe_dt, 0.25);
  EXPECT_EQ(p.probe_hold, 0.5);
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
output:
  probe_dt: 0
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 13, "output.probe_dt", "must be > 0 (got 0)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
output:
  probe_dt: 0.0001
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 13, "output.probe_dt", "must be >= time.dt = 0.001"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
output:
  probe_dt: 2
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 13, "output.probe_dt", "must be <= time.duration = 1"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
output:
  probe_hold: 20
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 15, "output.probe_hold", "must be <= 10 (got 20)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
  dt: 0.01
output:
  probe_hold: 0.05
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 15, "output.probe_hold", "must be >= 10 time.dt = 0.1"}));
}

TEST(SceneErrors, BadEnums) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  type: pid
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 9, "controller.type", "expected one of wrist, tip, adaptive, external, got 'pid'"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
    mode: loose
)", {6, 11, "trials.0.mode", "expected one of free, locked, adjust, got 'loose'"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
orifice:
  type: sponge
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 9, "orifice.type", "expected one of jacobian, fulcrum, foam, rectal, fem, got 'sponge'"}));
}

TEST(SceneErrors, OrificeKeysBelongToTheirType) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
orifice:
  type: fulcrum
  network: {spacing: 0.01}
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 12, "orifice.network", "only allowed with orifice types 'foam' and 'rectal'"}));
  // the network is implicit (any relaxation time is stable), but its friction springs
  // pull the instrument explicitly: too stiff for the scene's step is an error
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
  dt: 0.002
orifice:
  type: foam
  network:
    friction_stiffness: 20000
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {7, 25, "orifice.network.friction_stiffness", "the friction springs are unstable at this step"}));
  // a long-term modulus above the instantaneous one, and mu_s < mu_k
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
orifice:
  type: rectal
  network:
    long_term_ratio: 1.5
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {6, 22, "orifice.network.long_term_ratio", "must be <= 1"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
orifice:
  type: foam
  network: {friction: 0.3, static_friction: 0.2}
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {5, 45, "orifice.network.static_friction", "static_friction = 0.2 must be >= friction = 0.3"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
  settle: {max: 5, tip_speed: -1}
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {3, 31, "time.settle.tip_speed", "must be > 0"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
orifice:
  type: sponge
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 9, "orifice.type", "expected one of jacobian, fulcrum, foam, rectal, fem, got 'sponge'"}));
}

TEST(SceneErrors, DuplicateKey) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
  duration: 2
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {3, 3, "time.duration", "duplicate key 'duration' (first at line 2)"}));
}

TEST(SceneErrors, DuplicateTrialName) {
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
  - name: a
    delta_T: [0, 0, 0.01]
)", {6, 11, "trials.1.name", "duplicate trial name 'a' (first at line 4)"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a b
    delta_T: [0, 0, 0]
)", {4, 11, "trials.0.name", "must match [A-Za-z0-9_-]+ (got 'a b')"}));
}

TEST(SceneErrors, MissingRequiredKeys) {
  EXPECT_TRUE(one_error(R"(seed: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {1, 1, "time", "missing required key 'time'"}));
  EXPECT_TRUE(one_error(R"(time:
  dt: 0.001
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {2, 3, "time.duration", "missing required key 'duration'"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
  - name: b
    delta_T: [0, 0, 0]
)", {4, 5, "trials.0.delta_T", "missing required key 'delta_T'"}));
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials: []
)", {3, 9, "trials", "at least one trial"}));
}

TEST(SceneErrors, SingularJHat0) {
  // Exactly singular, at the scene level.
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
controller:
  J_hat0: [[1, 0, 0], [0, 1, 0], [0, 0, 0]]
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {4, 11, "controller.J_hat0", "J_hat0 is singular (or nearly): the controller must invert it"}));
  // Nearly singular (Hadamard ratio 7e-5), written in a trial's controller.
  EXPECT_TRUE(one_error(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0]
  - name: b
    delta_T: [0, 0, 0]
    controller:
      J_hat0: [[1, 0, 0], [0, 1, 0], [1, 1, 1.0e-4]]
)", {9, 15, "trials.1.controller.J_hat0", "J_hat0 is singular (or nearly)"}));
  // Well conditioned but badly scaled is fine: the ratio is scale-free.
  EXPECT_NO_THROW(parse_scene(R"(time: {duration: 1}
controller: {J_hat0: [[1.0e-6, 0, 0], [0, 1.0e+3, 0], [0, 0, 1]]}
trials: [{name: a, delta_T: [0, 0, 0]}]
)", "s.yaml"));
}

TEST(SceneErrors, YamlSyntaxError) {
  const auto ds = errors_of(R"(time:
  duration: 1
trials:
  - name: a
    delta_T: [0, 0, 0
  - name: b
)");
  ASSERT_EQ(ds.size(), 1u) << dump(ds);
  EXPECT_EQ(ds[0].loc.file, "s.yaml");
  EXPECT_EQ(ds[0].loc.line, 6);
  EXPECT_EQ(ds[0].path, "");
  EXPECT_NE(ds[0].message.find("end of sequence flow not found"), std::string::npos);
  EXPECT_TRUE(one_error("time:\n  duration: 1\n trials: []\n", {3, 2, "", "end of map not found"}));
  EXPECT_TRUE(one_error("time:\n  duration: 1\n\ttrials: []\n", {3, 1, "", "illegal tab"}));
}

TEST(SceneErrors, TopLevelMustBeAMap) {
  EXPECT_TRUE(one_error("- 1\n- 2\n", {1, 1, "", "the scene must be a map of keys, got a list"}));
  EXPECT_TRUE(one_error("", {1, 1, "", "the scene is empty"}));
  EXPECT_TRUE(one_error("# only a comment\n", {1, 1, "", "the scene is empty"}));
}

TEST(SceneErrors, HostileYamlIsAnErrorNotACrash) {
  // A self-referencing alias names a node still open.
  EXPECT_TRUE(one_error("time: &a [*a]\n", {1, 11, "time.0", "a recursive alias"}));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "robot: {q0: ~}\n", {6, 13, "robot.q0", "got null"}));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "---\nseed: 2\n",
                        {6, 1, "", "expected one YAML document, found another here"}));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "[1]: 2\n", {6, 1, "", "map keys must be plain scalars"}));
}

TEST(SceneErrors, AllErrorsReportedInFileOrder) {
  const auto ds = errors_of(R"(seed: x
time:
  duration: 0
  dt: 1
robot:
  gravity: [0, 0]
controller:
  type: pid
  J_hat0: [[0, 0, 0], [0, 1, 0], [0, 0, 1]]
trials:
  - name: a
    delta_T: [0, 0, .nan]
    speed: 3
  - name: a
)");
  ASSERT_EQ(ds.size(), 10u) << dump(ds);
  EXPECT_TRUE(matches(ds[0], {1, 7, "seed", "expected a non-negative integer, got 'x'"}));
  EXPECT_TRUE(matches(ds[1], {3, 13, "time.duration", "must be > 0"}));
  EXPECT_TRUE(matches(ds[2], {4, 7, "time.dt", "must be <= 0.05"}));
  EXPECT_TRUE(matches(ds[3], {6, 12, "robot.gravity", "got 2 items"}));
  EXPECT_TRUE(matches(ds[4], {8, 9, "controller.type", "expected one of"}));
  EXPECT_TRUE(matches(ds[5], {9, 11, "controller.J_hat0", "singular"}));
  EXPECT_TRUE(matches(ds[6], {12, 21, "trials.0.delta_T.2", "must be finite"}));
  EXPECT_TRUE(matches(ds[7], {13, 5, "trials.0.speed", "unknown key 'speed'"}));
  EXPECT_TRUE(matches(ds[8], {14, 5, "trials.1.delta_T", "missing required key"}));
  EXPECT_TRUE(matches(ds[9], {14, 11, "trials.1.name", "duplicate trial name 'a'"}));
}

// ---- overrides --------------------------------------------------------------------

TEST(SceneOverrides, ScalarListAndMatrixValues) {
  const Scene s = parse_scene(kFullScene, "s.yaml",
                              {"controller.kp=3", "trials.0.delta_T=[0, 0.01, 0]",
                               "trials.1.delta_T.2=0.03",
                               "controller.J_hat0=[[1,0,0],[0,1,0],[0,0,1]]", "seed=42"});
  EXPECT_DOUBLE_EQ(s.controller.kp, 3);
  EXPECT_DOUBLE_EQ(s.trials[0].controller.kp, 3);   // trials inherit the overridden value
  EXPECT_DOUBLE_EQ(s.trials[1].controller.kp, 80);  // ... unless they set their own
  EXPECT_TRUE(s.trials[0].delta_T.isApprox(Vec3(0, 0.01, 0)));
  EXPECT_TRUE(s.trials[1].delta_T.isApprox(Vec3(0, -0.02, 0.03)));
  EXPECT_TRUE(s.controller.J_hat0.isApprox(Mat3::Identity()));
  EXPECT_TRUE(s.trials[2].controller.J_hat0.isApprox(Mat3::Identity()));
  EXPECT_EQ(s.seed, 42u);
}

TEST(SceneOverrides, CreatesMissingKeys) {
  const Scene s = parse_scene(kMinimal, "s.yaml",
                              {"controller.broyden.alpha=0.25", "metrics.divergence=0.1",
                               "trials.0.controller={type: wrist}", "time.dt=0.002"});
  EXPECT_DOUBLE_EQ(s.controller.broyden.alpha, 0.25);
  EXPECT_DOUBLE_EQ(*s.metrics.divergence, 0.1);
  EXPECT_EQ(s.trials[0].controller.type, ControllerType::wrist);
  EXPECT_DOUBLE_EQ(s.trials[0].controller.broyden.alpha, 0.25);
  EXPECT_DOUBLE_EQ(s.dt, 0.002);
  // Later overrides see earlier ones.
  const Scene t = parse_scene(kMinimal, "s.yaml", {"seed=1", "seed=2"});
  EXPECT_EQ(t.seed, 2u);
}

TEST(SceneOverrides, BadValueIsLocatedInTheOverride) {
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "time.dt", "expected a number, got 'abc'", "--set time.dt=abc"},
                        {"time.dt=abc"}));
  // Columns count inside VALUE.
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 23, "controller.J_hat0.2.2", "expected a number, got 'x'",
                         "--set controller.J_hat0=[[1,0,0],[0,1,0],[0,0,x]]"},
                        {"controller.J_hat0=[[1,0,0],[0,1,0],[0,0,x]]"}));
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "controller.J_hat0", "J_hat0 is singular",
                         "--set controller.J_hat0=[[1,0,0],[0,1,0],[0,0,0]]"},
                        {"controller.J_hat0=[[1,0,0],[0,1,0],[0,0,0]]"}));
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "controller.kp", "expected a number, got null", "--set controller.kp="},
                        {"controller.kp="}));
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "trials.0.delta_T", "end of sequence flow not found",
                         "--set trials.0.delta_T=[0,1"},
                        {"trials.0.delta_T=[0,1"}));
}

TEST(SceneOverrides, BadPath) {
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "trials.3.delta_T", "index 3 is out of range: 'trials' has 1 item",
                         "--set trials.3.delta_T=[0,0,0]"},
                        {"trials.3.delta_T=[0,0,0]"}));
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "trials.first.name", "'trials' is a list: expected an index, got 'first'",
                         "--set trials.first.name=b"},
                        {"trials.first.name=b"}));
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "controller.kpp", "unknown key 'kpp'", "--set controller.kpp=1"},
                        {"controller.kpp=1"}));
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "time.duration.x", "cannot set 'x' inside 'time.duration': it is a scalar",
                         "--set time.duration.x=1"},
                        {"time.duration.x=1"}));
  EXPECT_TRUE(one_error(kMinimal,
                        {1, 1, "time..dt", "empty key", "--set time..dt=1"},
                        {"time..dt=1"}));
}

TEST(SceneOverrides, Malformed) {
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "", "expected PATH=VALUE, got 'time.dt' (no '=')", "--set time.dt"},
                        {"time.dt"}));
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "", "empty PATH", "--set =3"}, {"=3"}));
}

TEST(SceneOverrides, ErrorsComeAfterTheFilesInSetOrder) {
  const auto ds = errors_of(R"(time:
  duration: 1
  dt: 9
trials:
  - name: a
    delta_T: [0, 0, 0]
)", {"controller.kp=-1", "nope", "controller.ki=x"});
  ASSERT_EQ(ds.size(), 4u) << dump(ds);
  EXPECT_TRUE(matches(ds[0], {3, 7, "time.dt", "must be <= 0.05"}));
  EXPECT_TRUE(matches(ds[1], {1, 1, "controller.kp", "must be >= 0 (got -1)", "--set controller.kp=-1"}));
  EXPECT_TRUE(matches(ds[2], {1, 1, "", "no '='", "--set nope"}));
  EXPECT_TRUE(matches(ds[3], {1, 1, "controller.ki", "expected a number", "--set controller.ki=x"}));
}

// ---- messages and files -----------------------------------------------------------

TEST(SceneMessages, DiagnosticFormat) {
  EXPECT_EQ((Diagnostic{{"a.yaml", 3, 7}, "trials.0.delta_T", "expected a number"}).str(),
            "a.yaml:3:7: error: trials.0.delta_T: expected a number");
  EXPECT_EQ((Diagnostic{{"a.yaml", 2, 1}, "", "illegal map value"}).str(),
            "a.yaml:2:1: error: illegal map value");
  EXPECT_EQ((Diagnostic{{"a.yaml", 0, 0}, "", "cannot read scene file"}).str(),
            "a.yaml: error: cannot read scene file");
  std::vector<Diagnostic> two(2);
  two[0] = Diagnostic{SourceLoc{"f", 1, 2}, "x", "m1"};
  two[1] = Diagnostic{SourceLoc{"f", 3, 4}, "", "m2"};
  const SceneError e(two);
  EXPECT_STREQ(e.what(), "f:1:2: error: x: m1\nf:3:4: error: m2");
  EXPECT_EQ(e.diagnostics().size(), 2u);
}

TEST(SceneMessages, EnumNames) {
  EXPECT_STREQ(to_string(OrificeType::jacobian), "jacobian");
  EXPECT_STREQ(to_string(OrificeType::fulcrum), "fulcrum");
  EXPECT_STREQ(to_string(OrificeType::foam), "foam");
  EXPECT_STREQ(to_string(OrificeType::rectal), "rectal");
  EXPECT_STREQ(to_string(ControllerType::wrist), "wrist");
  EXPECT_STREQ(to_string(ControllerType::tip), "tip");
  EXPECT_STREQ(to_string(ControllerType::adaptive), "adaptive");
  EXPECT_STREQ(to_string(Increment::consecutive), "consecutive");
  EXPECT_STREQ(to_string(Increment::accumulated), "accumulated");
  EXPECT_STREQ(to_string(Mode::free), "free");
  EXPECT_STREQ(to_string(Mode::locked), "locked");
  EXPECT_STREQ(to_string(Mode::adjust), "adjust");
}

TEST(SceneFiles, LoadSceneReadsAFile) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("keyhole_test_parse_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "probe-1.yaml";
  std::ofstream(file) << kMinimal;
  const Scene s = load_scene(file.string(), {"seed=5"});
  EXPECT_EQ(s.name, "probe-1");
  EXPECT_EQ(s.file, file.string());
  EXPECT_EQ(s.seed, 5u);

  // Errors name the path as given.
  std::ofstream(file) << "time: {duration: 1}\ntrials: [{name: a, delta_T: [1, 0, 0]}]\n";
  try {
    load_scene(file.string());
    ADD_FAILURE() << "expected a SceneError";
  } catch (const SceneError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u);
    EXPECT_EQ(e.diagnostics()[0].loc.file, file.string());
    EXPECT_EQ(e.diagnostics()[0].loc.line, 2);
  }
  std::filesystem::remove_all(dir);
}

TEST(SceneFiles, UnreadableFile) {
  for (const std::string& path : {std::string("/nonexistent/keyhole/scene.yaml"),
                                 std::filesystem::temp_directory_path().string()}) {
    try {
      load_scene(path);
      ADD_FAILURE() << "expected a SceneError for " << path;
    } catch (const SceneError& e) {
      ASSERT_EQ(e.diagnostics().size(), 1u);
      EXPECT_EQ(e.diagnostics()[0].str(), path + ": error: cannot read scene file");
    }
  }
}

// ---- hostile input: each fails fast, located, in bounded memory -------------------

TEST(SceneHostile, StrayCommaIsAnErrorNotAnEndlessLoop) {
  // yaml-cpp 0.7's LoadAll never ends on these (and grows memory until it fails)
  EXPECT_TRUE(one_error(",", {1, 1, "", "not valid YAML here"}));
  for (const char* text : {"&a ,", "!x ,", "time: 1\n,"}) {
    const auto ds = errors_of(text);
    ASSERT_EQ(ds.size(), 1u) << text << dump(ds);
    EXPECT_EQ(ds[0].loc.line, text[0] == 't' ? 2 : 1) << dump(ds);
  }
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "seed", "not valid YAML here", "--set seed=,"}, {"seed=,"}));
}

TEST(SceneHostile, DeepNestingIsLocated) {
  const std::string deep = "time: " + std::string(10000, '[') + std::string(10000, ']') + "\n";
  const auto ds = errors_of(deep);
  ASSERT_EQ(ds.size(), 1u) << dump(ds);
  // the 64th bracket opens level 65 (the map is level 1)
  EXPECT_TRUE(matches(ds[0], {1, 7 + scene::kMaxTreeDepth - 1, ds[0].path, "nesting deeper than 64 levels"}));
  // block style too
  std::string block = "time:\n";
  for (int i = 0; i < 100; ++i) block += std::string(2 * i + 2, ' ') + "k" + std::to_string(i) + ":\n";
  const auto db = errors_of(block);
  ASSERT_EQ(db.size(), 1u) << dump(db);
  EXPECT_NE(db[0].message.find("nesting deeper than 64"), std::string::npos);
  EXPECT_EQ(db[0].loc.line, 65);
}

TEST(SceneHostile, AliasBombHitsTheNodeCap) {
  // 9^8 = 43 million values when expanded; refused at the alias that crosses the cap
  std::string bomb = "a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]\n";
  for (int i = 1; i <= 8; ++i) {
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 9; ++k) bomb += (k ? ", *a" : "*a") + std::to_string(i - 1);
    bomb += "]\n";
  }
  const auto ds = errors_of(bomb);
  ASSERT_EQ(ds.size(), 1u) << dump(ds);
  EXPECT_NE(ds[0].message.find("more than 100000 values in the document (an alias bomb?)"),
            std::string::npos);
  EXPECT_EQ(ds[0].loc.line, 6);  // a5 holds 9^6 = 531441 values: its aliases cross the cap
  // the same under a --set value
  const auto dv = errors_of(kMinimal, {"robot=" + std::string("{a: &a [1,1,1,1,1,1,1,1,1,1], b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a,*a], "
                                                            "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b,*b], d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c,*c], "
                                                            "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d,*d], f: [*e,*e,*e,*e,*e,*e,*e,*e,*e,*e]}")});
  ASSERT_EQ(dv.size(), 1u) << dump(dv);
  EXPECT_NE(dv[0].message.find("alias bomb"), std::string::npos);
}

TEST(SceneHostile, LongOverridePathsAreRefusedBeforeAnyCopy) {
  std::string path = "a";
  for (std::size_t i = 0; i < kMaxOverrideDepth; ++i) path += ".a";  // one key too many
  const auto ds = errors_of(kMinimal, {path + "=1"});
  ASSERT_EQ(ds.size(), 1u) << dump(ds);
  EXPECT_NE(ds[0].message.find("override path deeper than 16 keys"), std::string::npos);
  std::string huge = "a";
  for (int i = 0; i < 20000; ++i) huge += ".a";
  const auto dh = errors_of(kMinimal, {huge + "=1"});
  ASSERT_EQ(dh.size(), 1u) << dump(dh);
  EXPECT_NE(dh[0].message.find("override longer than 4096 bytes"), std::string::npos);
  EXPECT_LT(dh[0].loc.file.size(), 100u);  // the location does not carry the override
}

TEST(SceneHostile, QuotedOrTaggedStringsAreNotNumbers) {
  for (const char* v : {"'0.5'", "\"0.5\"", "!!str 0.5"}) {
    EXPECT_TRUE(one_error(kMinimal, {1, 1, "controller.kp", "expected a number, got the string '0.5'",
                                     std::string("--set controller.kp=") + v},
                          {std::string("controller.kp=") + v}));
  }
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "seed", "expected a non-negative integer, got '5'", "--set seed='5'"},
                        {"seed='5'"}));
  // explicit numeric tags are numbers
  EXPECT_DOUBLE_EQ(parse_scene(kMinimal, "s.yaml", {"controller.kp=!!float 0.5"}).controller.kp, 0.5);
}

TEST(SceneHostile, HugeJacobiansAreOutOfRangeNotSingular) {
  const auto ds = errors_of(kMinimal, {"controller.J_hat0=[[1e308,0,0],[0,1e308,0],[0,0,1e308]]"});
  ASSERT_EQ(ds.size(), 3u) << dump(ds);
  for (const Diagnostic& d : ds) {
    EXPECT_NE(d.message.find("must be <= 1000 (got 1e308)"), std::string::npos) << d.str();
    EXPECT_EQ(d.message.find("singular"), std::string::npos) << d.str();
  }
  EXPECT_EQ(errors_of(kMinimal, {"orifice.jacobian=[[1e300,0,0],[0,1e300,0],[0,0,1e300]]"}).size(), 3u);
  // tiny rows: the plain product of row norms underflows to 0, the scaled ratio is 1
  const Scene s = parse_scene(kMinimal, "s.yaml", {"controller.J_hat0=[[1e-200,0,0],[0,1e-200,0],[0,0,1e-200]]"});
  EXPECT_DOUBLE_EQ(s.controller.J_hat0(1, 1), 1e-200);
  // and a truly singular one still is
  const auto dsing = errors_of(kMinimal, {"controller.J_hat0=[[1e-200,0,0],[2e-200,0,0],[0,0,1]]"});
  ASSERT_EQ(dsing.size(), 1u) << dump(dsing);
  EXPECT_NE(dsing[0].message.find("singular"), std::string::npos);
}

TEST(SceneHostile, DiagnosticsAreEscapedAndCapped) {
  const auto ds = errors_of(kMinimal, {"controller.type=\"a\\nb\\x01\xff\""});
  ASSERT_EQ(ds.size(), 1u) << dump(ds);
  const std::string line = ds[0].str();
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("got 'a\\nb\\x01\\xFF'"), std::string::npos) << line;
  EXPECT_EQ(escape("\xff\xc3(\xe2\x82\xac\x7f\t"), "\\xFF\\xC3(\xe2\x82\xac\\x7F\\t");
  EXPECT_TRUE(valid_utf8("\xe2\x82\xac"));
  EXPECT_FALSE(valid_utf8("\xed\xa0\x80"));  // a surrogate
  EXPECT_FALSE(valid_utf8("\xc0\xaf"));      // overlong

  std::string many = "time:\n  duration: 1\ntrials:\n";
  for (int i = 0; i < 1000; ++i) many += "  - {name: t" + std::to_string(i) + ", delta_T: x}\n";
  try {
    parse_scene(many, "s.yaml");
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.diagnostics().size(), 1000u);
    const std::string what = e.what();
    EXPECT_EQ(std::count(what.begin(), what.end(), '\n'), 20);  // 20 lines, then the tally
    EXPECT_NE(what.find("\n... and 980 more errors"), std::string::npos);
    EXPECT_EQ(format_diagnostics(e.diagnostics()), what);
  }
}

TEST(SceneHostile, NamesAreValidatedWhereverTheyComeFrom) {
  const std::string body = "time: {duration: 1}\ntrials: [{name: a, delta_T: [0, 0, 0]}]\n";
  // derived from the file name
  for (const char* file : {"...yaml", "dir/a b.yaml", "x\ny.yaml"}) {
    const auto ds = errors_of_file(body, file);
    ASSERT_EQ(ds.size(), 1u) << file << dump(ds);
    EXPECT_EQ(ds[0].path, "name");
    EXPECT_NE(ds[0].message.find("taken from the file name"), std::string::npos) << ds[0].str();
    EXPECT_NE(ds[0].message.find("give the scene a `name:`"), std::string::npos) << ds[0].str();
    EXPECT_NO_THROW(parse_scene("name: ok\n" + body, file));  // a name: fixes it
  }
  const auto dl = errors_of_file(body, std::string(101, 'n') + ".yaml");
  ASSERT_EQ(dl.size(), 1u) << dump(dl);
  EXPECT_NE(dl[0].message.find("at most 100 characters"), std::string::npos);
  EXPECT_NO_THROW(parse_scene(body, std::string(100, 'n') + ".yaml"));
  // a path that is not UTF-8 (it is written to summary.json)
  const auto du = errors_of_file("name: ok\n" + body, "d\xff/s.yaml");
  ASSERT_EQ(du.size(), 1u) << dump(du);
  EXPECT_NE(du[0].message.find("not valid UTF-8"), std::string::npos);
  // given names
  EXPECT_TRUE(one_error("name: " + std::string(101, 'n') + "\n" + body,
                        {1, 7, "name", "must be at most 100 characters (got 101)"}));
  EXPECT_TRUE(one_error("time: {duration: 1}\ntrials: [{name: " + std::string(101, 't') + ", delta_T: [0, 0, 0]}]\n",
                        {2, 17, "trials.0.name", "must be at most 100 characters"}));
}

TEST(SceneHostile, TrialNamesMustNotCollideWithCampaignNames) {
  const std::string text = R"(time: {duration: 1}
campaign: {trials_per_controller: 2}
trials:
  - name: mine
    delta_T: [0, 0, 0]
  - name: tip_01
    delta_T: [0, 0, 0]
)";
  EXPECT_TRUE(one_error(text, {6, 11, "trials.1.name", "trial name 'tip_01' is also a name the campaign generates"}));
  EXPECT_EQ(parse_scene(text, "s.yaml", {"trials.1.name=tip_02"}).trials.size(), 6u);
}

TEST(SceneHostile, MeshChecksCanBeSkipped) {
  const std::string text = std::string(kMinimal) + "render: {times: [0.5], meshes: {instrument: nowhere.obj}}\n";
  EXPECT_TRUE(one_error(text, {6, 45, "render.meshes.instrument", "cannot load mesh"}));
  const Scene s = parse_scene(text, "s.yaml", {}, nullptr);
  EXPECT_EQ(s.render.instrument_mesh, "nowhere.obj");
  EXPECT_TRUE(s.render.link_meshes[0].empty());
}

TEST(SceneHostile, HugeFilesAreCappedWhenRead) {
  EXPECT_THROW(
      {
        try {
          load_scene("/dev/zero");
        } catch (const SceneError& e) {
          EXPECT_EQ(e.diagnostics()[0].message, "scene larger than 1048576 bytes");
          throw;
        }
      },
      SceneError);
}


// ---- the estimator family ----------------------------------------------------------

TEST(SceneEstimator, DefaultIsBroydenAndKeysAreRead) {
  EXPECT_EQ(parse_scene(kMinimal, "s.yaml").controller.estimator.type, EstimatorType::broyden);
  const Scene s = parse_scene(R"(time: {duration: 1}
controller:
  type: adaptive
  estimator: {type: kalman, sigma0: 0.5, Q: [[1e-9, 0, 0], [0, 1e-9, 0], [0, 0, 0]], R: [[1e-8, 1e-9, 0], [1e-9, 1e-8, 0], [0, 0, 1e-8]]}
trials:
  - {name: a, delta_T: [0, 0, 0]}
  - {name: b, delta_T: [0, 0, 0], controller: {estimator: {type: rls, lambda: 0.9}}}
)", "s.yaml");
  const EstimatorConfig& k = s.trials[0].controller.estimator;
  EXPECT_EQ(k.type, EstimatorType::kalman);
  const auto kalman = control::estimator_kind(EstimatorType::kalman).params;
  EXPECT_DOUBLE_EQ(param_number(k.values, kalman, "sigma0"), 0.5);
  EXPECT_DOUBLE_EQ(param_matrix(k.values, kalman, "Q")(2, 2), 0.0);  // Q = 0 along a direction is legitimate
  EXPECT_DOUBLE_EQ(param_matrix(k.values, kalman, "R")(0, 1), 1e-9);
  EXPECT_DOUBLE_EQ(param_matrix(k.values, kalman, "R")(2, 2), 1e-8);
  const EstimatorConfig& r = s.trials[1].controller.estimator;
  EXPECT_EQ(r.type, EstimatorType::rls);
  const auto rls = control::estimator_kind(EstimatorType::rls).params;
  EXPECT_DOUBLE_EQ(param_number(r.values, rls, "lambda"), 0.9);
  EXPECT_DOUBLE_EQ(param_number(r.values, rls, "p0"), 1e10);  // a new kind: its defaults, not the scene's
}

TEST(SceneEstimator, BadValuesAreLocated) {
  const std::string head = "time: {duration: 1}\ntrials: [{name: a, delta_T: [0, 0, 0]}]\ncontroller:\n  type: adaptive\n";
  EXPECT_TRUE(one_error(head + "  estimator: {type: rls, lambda: 0}\n",
                        {5, 34, "controller.estimator.lambda", "must be > 0 (got 0)"}));
  EXPECT_TRUE(one_error(head + "  estimator: {type: rls, lambda: 1.5}\n",
                        {5, 34, "controller.estimator.lambda", "must be <= 1 (got 1.5)"}));
  EXPECT_TRUE(one_error(head + "  estimator: {type: kalman, R: [[1, 0, 0], [0, 0, 0], [0, 0, 1]]}\n",
                        {5, 32, "controller.estimator.R", "must be positive definite"}));
  EXPECT_TRUE(one_error(head + "  estimator: {type: kalman, Q: [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}\n",
                        {5, 32, "controller.estimator.Q", "must be positive semidefinite"}));
  EXPECT_TRUE(one_error(head + "  estimator: {type: kalman, R: [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}\n",
                        {5, 32, "controller.estimator.R", "must be symmetric"}));
  EXPECT_TRUE(one_error(head + "  estimator: {type: broyden, lambda: 0.9}\n",
                        {5, 38, "controller.estimator.lambda", "not used by the broyden estimator"}));
  EXPECT_TRUE(one_error(head + "  estimator: {type: newton}\n",
                        {5, 21, "controller.estimator.type", "expected one of fixed, broyden, rls, kalman, dynamic_broyden"}));
  // an estimator for the wrist law, in the same map as its type
  EXPECT_TRUE(one_error(R"(time: {duration: 1}
trials:
  - name: a
    delta_T: [0, 0, 0]
    controller: {type: wrist, estimator: {type: rls}}
)", {5, 42, "trials.0.controller.estimator", "the wrist law is open loop at the tip"}));
  EXPECT_TRUE(one_error(head, {1, 1, "controller.estimator.lambda", "must be <= 1 (got 2)",
                              "--set controller.estimator.lambda=2"},
                        {"controller.estimator.type=rls", "controller.estimator.lambda=2"}));
}


// ---- sensors -----------------------------------------------------------------------

TEST(SceneSensors, KeysAreReadAndDefaultsArePerfect) {
  EXPECT_FALSE(parse_scene(kMinimal, "s.yaml").sensors.any());
  const Scene s = parse_scene(std::string(kMinimal) +
                                  "sensors: {tip: {rate_hz: 20, latency_s: 0.05, noise_sd: 3e-4, dropout: 0.1},"
                                  " encoders: {resolution_rad: 1e-4}}\n",
                              "s.yaml");
  EXPECT_TRUE(s.sensors.tip.enabled);
  EXPECT_EQ(s.sensors.tip.type, SensorType::sampled);  // the role's kind, not written
  EXPECT_DOUBLE_EQ(sensor::number(s.sensors.tip, "rate_hz"), 20);
  EXPECT_DOUBLE_EQ(sensor::number(s.sensors.tip, "latency_s"), 0.05);
  EXPECT_DOUBLE_EQ(sensor::number(s.sensors.tip, "noise_sd"), 3e-4);
  EXPECT_DOUBLE_EQ(sensor::number(s.sensors.tip, "dropout"), 0.1);
  EXPECT_EQ(s.sensors.encoders.type, SensorType::quantized);
  EXPECT_DOUBLE_EQ(sensor::number(s.sensors.encoders, "resolution_rad"), 1e-4);
  EXPECT_FALSE(s.sensors.target.enabled);
}

TEST(SceneSensors, BadValuesAreLocated) {
  const std::string head = std::string(kMinimal) + "sensors:\n  tip:\n";
  EXPECT_TRUE(one_error(head + "    rate_hz: 2000\n",
                        {8, 14, "sensors.tip.rate_hz", "must be <= the control rate 1 / time.dt = 1000 Hz (got 2000)"}));
  EXPECT_TRUE(one_error(head + "    rate_hz: 300\n",
                        {8, 14, "sensors.tip.rate_hz", "the sample period 1 / rate_hz must be a whole number of time.dt"}));
  EXPECT_TRUE(one_error(head + "    latency_s: 0.0505\n",
                        {8, 16, "sensors.tip.latency_s", "the latency must be a whole number of time.dt = 0.001 (got 0.0505, 50.5 steps)"}));
  EXPECT_TRUE(one_error(head + "    noise_sd: -1e-4\n", {8, 15, "sensors.tip.noise_sd", "must be >= 0 (got -1e-4)"}));
  EXPECT_TRUE(one_error(head + "    dropout: 1\n", {8, 14, "sensors.tip.dropout", "must be < 1 (got 1)"}));
  EXPECT_TRUE(one_error(head + "    fps: 30\n", {8, 5, "sensors.tip.fps", "unknown key 'fps'"}));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "sensors: {encoders: {resolution_rad: 0}}\n",
                        {6, 38, "sensors.encoders.resolution_rad", "must be > 0 (got 0)"}));
  EXPECT_TRUE(one_error(kMinimal, {1, 1, "sensors.tip.noise_sd", "must be >= 0 (got -0.001)",
                                   "--set sensors.tip.noise_sd=-0.001"},
                        {"sensors.tip.noise_sd=-0.001"}));
}

TEST(SceneSensors, EachRoleTakesTheKindsThatFillIt) {
  // every role has a default kind that fills it, and only the kinds that fill a role
  // are named for it
  for (sensor::Role r : sensor::kRoles) EXPECT_TRUE(sensor::kind_of(sensor::default_type(r)).fills(r));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "sensors:\n  tip: {type: quantized}\n",
                        {7, 15, "sensors.tip.type", "expected one of sampled"}));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "sensors:\n  encoders: {type: sampled}\n",
                        {7, 20, "sensors.encoders.type", "expected one of quantized"}));
  // written encoders quantize: their resolution is required
  EXPECT_TRUE(one_error(std::string(kMinimal) + "sensors:\n  encoders: {}\n",
                        {7, 13, "sensors.encoders.resolution_rad", "missing required key 'resolution_rad'"}));
  // the type written is the role's default: the same scene
  const Scene a = parse_scene(std::string(kMinimal) + "sensors: {tip: {type: sampled, rate_hz: 50}}\n", "s.yaml");
  const Scene b = parse_scene(std::string(kMinimal) + "sensors: {tip: {rate_hz: 50}}\n", "s.yaml");
  EXPECT_EQ(sensor::values_of(a.sensors.tip).v, sensor::values_of(b.sensors.tip).v);
  // an override of one key keeps the others the scene wrote
  const Scene c = parse_scene(std::string(kMinimal) + "sensors: {tip: {rate_hz: 50, noise_sd: 1e-4}}\n", "s.yaml",
                              {"sensors.tip.latency_s=0.02"});
  EXPECT_DOUBLE_EQ(sensor::number(c.sensors.tip, "rate_hz"), 50);
  EXPECT_DOUBLE_EQ(sensor::number(c.sensors.tip, "noise_sd"), 1e-4);
  EXPECT_DOUBLE_EQ(sensor::number(c.sensors.tip, "latency_s"), 0.02);
}

TEST(SceneSensors, EveryKindsDefaultsAreInItsRanges) {
  // a key's default is a value it accepts, unless the kind says in words what it is
  // (rate_hz: every control step) or that it is required
  for (std::size_t t = 0; t < std::size(kSensorNames); ++t) {
    const sensor::Kind& k = sensor::kind_of(static_cast<SensorType>(t));
    const auto in_range = [](const ParamSpec& p) {
      if (p.required || p.default_doc || p.type == ParamType::map) return;
      const int n = p.type == ParamType::vec3 ? 3 : 1;
      for (int i = 0; i < n; ++i) {
        const double v = p.def[static_cast<std::size_t>(i)];
        EXPECT_TRUE(p.lo_open ? v > p.lo : v >= p.lo) << p.key;
        EXPECT_TRUE(p.hi_open ? v < p.hi : v <= p.hi) << p.key;
      }
    };
    for (const ParamSpec& p : k.params()) {
      in_range(p);
      for (const ParamSpec& f : p.field_list()) in_range(f);
    }
  }
}

TEST(SceneSensors, ProbeFrameAndFieldOfView) {
  const Scene c = parse_scene(std::string(kMinimal) +
                                  "sensors: {target: {rate_hz: 20, frame: probe, fov: {shape: cone, half_angle_rad: 0.5, range: 0.06}}}\n",
                              "s.yaml");
  EXPECT_TRUE(sensor::probe_image(c.sensors));
  const sensor::FieldOfView cf = sensor::field_of_view(c.sensors);
  EXPECT_EQ(cf.shape, sensor::FovShape::cone);
  EXPECT_DOUBLE_EQ(cf.range, 0.06);
  EXPECT_DOUBLE_EQ(cf.half_angle_rad, 0.5);
  EXPECT_EQ(cf.axis, c.instrument.axis.normalized());  // the probe's own axis by default
  const Scene b = parse_scene(std::string(kMinimal) +
                                  "sensors: {target: {frame: probe, fov: {shape: box, half_size: [0.02, 0.01, 0.03]}}}\n",
                              "s.yaml");
  EXPECT_EQ(sensor::field_of_view(b.sensors).shape, sensor::FovShape::box);
  EXPECT_DOUBLE_EQ(sensor::field_of_view(b.sensors).half_size.z(), 0.03);
  const Scene r = parse_scene(std::string(kMinimal) + "sensors: {target: {rate_hz: 20}}\n", "s.yaml");
  EXPECT_FALSE(sensor::probe_image(r.sensors));
  EXPECT_EQ(sensor::field_of_view(r.sensors).shape, sensor::FovShape::none);
  // a written axis is normalised
  const Scene a = parse_scene(std::string(kMinimal) + "sensors: {target: {frame: probe, fov: {shape: cone, axis: [0, 0, 2], "
                                                    "half_angle_rad: 0.5, range: 0.06}}}\n",
                              "s.yaml");
  EXPECT_EQ(sensor::field_of_view(a.sensors).axis, Vec3(0, 0, 1));
}

TEST(SceneSensors, ProbeFrameBadInputIsLocated) {
  const std::string head = std::string(kMinimal) + "sensors:\n  target:\n";
  EXPECT_TRUE(one_error(head + "    frame: camera\n", {8, 12, "sensors.target.frame", "expected one of robot, probe"}));
  EXPECT_TRUE(one_error(head + "    fov: {shape: box, half_size: [0.01, 0.01, 0.01]}\n",
                        {8, 10, "sensors.target.fov", "a field of view needs frame: probe"}));
  EXPECT_TRUE(one_error(head + "    frame: probe\n    fov: {shape: box}\n",
                        {9, 10, "sensors.target.fov.half_size", "missing required key 'half_size'"}));
  EXPECT_TRUE(one_error(head + "    frame: probe\n    fov: {shape: cone, half_angle_rad: 2, range: 0.05}\n",
                        {9, 40, "sensors.target.fov.half_angle_rad", "must be <="}));
  EXPECT_TRUE(one_error(head + "    frame: probe\n    fov: {shape: box, half_size: [0.01, 0.01, 0.01], range: 0.1}\n",
                        {9, 61, "sensors.target.fov.range", "only a cone field of view has 'range'"}));
  EXPECT_TRUE(one_error(head + "    frame: probe\n    fov: {shape: box, half_size: [0.01, 0, 0.01]}\n",
                        {9, 41, "sensors.target.fov.half_size.1", "must be > 0 (got 0)"}));
  EXPECT_TRUE(one_error(std::string(kMinimal) + "sensors:\n  tip: {frame: probe}\n",
                        {7, 16, "sensors.tip.frame", "only the target's image (sensors.target) has a frame"}));
  // the controller knows only the image error: no tip tracker beside it
  EXPECT_TRUE(one_error(std::string(kMinimal) + "sensors:\n  tip: {rate_hz: 100}\n  target: {frame: probe}\n",
                        {7, 8, "sensors.tip", "sees only the image error"}));
  // nor the target's velocity
  EXPECT_TRUE(one_error(std::string(kMinimal) +
                            "sensors: {target: {frame: probe}}\ntarget: {type: sine, amplitude: [0.001, 0, 0], frequency_hz: 0.2, feed_forward: true}\n",
                        {7, 81, "target.feed_forward", "the target's velocity is not seen"}));
}


// ---- moving targets ----------------------------------------------------------------

TEST(SceneTarget, SceneAndTrialTargets) {
  const Scene s = parse_scene(R"(time: {duration: 1}
target: {type: sine, amplitude: [0.0002, 0, 0], frequency_hz: 0.25, phase_rad: 1, feed_forward: true}
trials:
  - {name: a, delta_T: [0, 0, 0]}
  - name: b
    delta_T: [0, 0, 0]
    target: {type: path, times: [0, 1], points: [[0, 0, 0], [0.001, 0, 0]], interpolation: cubic}
)", "s.yaml");
  EXPECT_EQ(s.trials[0].target.type, TargetType::sine);
  EXPECT_DOUBLE_EQ(target::number(s.trials[0].target, "frequency_hz"), 0.25);
  EXPECT_TRUE(s.trials[0].target.feed_forward);
  EXPECT_EQ(s.trials[1].target.type, TargetType::path);
  EXPECT_TRUE((target::number(s.trials[1].target, "interpolation") == 1));
  EXPECT_EQ(target::points(s.trials[1].target, "points").size(), 2u);
}

TEST(SceneTarget, BadValuesAreLocated) {
  const std::string head = std::string(kMinimal) + "target:\n";
  EXPECT_TRUE(one_error(head + "  type: sine\n  amplitude: [0.001, 0, 0]\n",
                        {7, 3, "target.frequency_hz", "missing required key 'frequency_hz'"}));
  EXPECT_TRUE(one_error(head + "  type: sine\n  frequency_hz: 600\n",
                        {8, 17, "target.frequency_hz", "must be < 500 (got 600)"}));
  EXPECT_TRUE(one_error(head + "  type: path\n  times: [0, 2, 1]\n  points: [[0, 0, 0], [0, 0, 0], [0, 0, 0]]\n",
                        {8, 17, "target.times.2", "times must increase"}));
  EXPECT_TRUE(one_error(head + "  type: path\n  times: [0, 1]\n  points: [[0, 0, 0]]\n",
                        {9, 11, "target.points", "expected one point per time"}));
  EXPECT_TRUE(one_error(head + "  frequency_hz: 1\n", {7, 17, "target.frequency_hz", "only a sine target has"}));
  EXPECT_TRUE(one_error(head + "  type: sine\n  frequency_hz: 1\n  feed_forward: yes\n",
                        {9, 17, "target.feed_forward", "expected true or false"}));
}

}  // namespace
}  // namespace keyhole
