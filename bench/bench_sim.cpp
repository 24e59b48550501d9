// Simulation cost: one step of a jacobian-orifice trial (µs per step and
// real-time factor), Bullet's bare step of the same arm (what keyhole's own stages
// add on top), and campaign throughput of run_scene with 1 and 2 threads.
//
// Scenes are built in code from default_scene() (fig07-like), so nothing here
// depends on the working directory.
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include "robot/apollo.hpp"
#include "robot/kinematics.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"
#include "sim/trial.hpp"
#include "sensor/sensor.hpp"
#include "orifice/orifice.hpp"
#include "target/target.hpp"

namespace keyhole::bench {


namespace {

constexpr double kDt = 0.002;  // fig07: 500 Hz physics and control

// fig07.yaml in code: the jacobian plant J = diag(-0.5, 1, -0.5), J_hat0 = J,
// kp 60, ki 20, kd 30, dt 2 ms; no trials yet.
Scene fig07_like(double duration) {
  Scene s = default_scene();
  s.name = "bench";
  s.seed = 1;
  s.duration = duration;
  s.dt = kDt;
  s.orifice.type = OrificeType::jacobian;
  orifice::set(s.orifice, "jacobian", paper_jacobian());
  s.controller.kp = 60.0;
  s.controller.ki = 20.0;
  s.controller.kd = 30.0;
  s.controller.J_hat0 = orifice::plant_jacobian(s.orifice);
  return s;
}

TrialConfig trial(const Scene& s, const std::string& name, ControllerType type,
                  const Vec3& delta_T) {
  TrialConfig t;
  t.name = name;
  t.delta_T = delta_T;
  t.mode = Mode::adjust;
  t.controller = s.controller;
  t.controller.type = type;
  return t;
}

// ---------------------------------------------------------------------------------
// One simulation step: sense -> estimate -> control -> actuate -> physics -> log.
// The trial is rebuilt (timer paused) when it ends, so every iteration is a step.

void sim_step(benchmark::State& state, ControllerType type, bool tracking = false) {
  Scene s = fig07_like(20.0);
  s.trials.push_back(trial(s, "step", type, Vec3(0.010, 0.0, 0.0)));
  if (tracking) {
    // the measure and target stages at work: a noisy, late tip tracker, a noisy,
    // late 20 Hz image of a breathing-like target, fed forward
    s.sensors.tip = sensor::config(SensorType::sampled);
    sensor::set(s.sensors.tip, "rate_hz", 100.0);
    sensor::set(s.sensors.tip, "latency_s", 0.02);
    sensor::set(s.sensors.tip, "noise_sd", 1e-4);
    s.sensors.target = sensor::config(SensorType::sampled);
    sensor::set(s.sensors.target, "rate_hz", 20.0);
    sensor::set(s.sensors.target, "latency_s", 0.05);
    sensor::set(s.sensors.target, "noise_sd", 3e-4);
    TargetConfig& g = s.trials.back().target;
    g.type = TargetType::sine;
    target::set(g, "amplitude", Vec3(Vec3(3e-4, 2e-4, 0.0)));
    target::set(g, "frequency_hz", 0.25);
    g.feed_forward = true;
  }
  const auto model = sim::make_model(s);
  const TrialConfig& cfg = model->scene.trials.front();
  auto t = std::make_unique<sim::Trial>(model, cfg);
  std::int64_t restarts = 0;
  for (auto _ : state) {
    if (!t->step()) {  // the last step of a trial is a real step too
      state.PauseTiming();
      if (t->finish().status == sim::Status::diverged) fail(state, "the trial diverged");
      t = std::make_unique<sim::Trial>(model, cfg);
      ++restarts;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(t->tip());
  }
  state.counters["rtf"] =
      benchmark::Counter(kDt * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["restarts"] = static_cast<double>(restarts);
}

void BM_sim_step_jacobian_wrist(benchmark::State& st) { sim_step(st, ControllerType::wrist); }
void BM_sim_step_jacobian_tip(benchmark::State& st) { sim_step(st, ControllerType::tip); }
void BM_sim_step_jacobian_adaptive(benchmark::State& st) { sim_step(st, ControllerType::adaptive); }
void BM_sim_step_jacobian_adaptive_tracking(benchmark::State& st) {
  sim_step(st, ControllerType::adaptive, true);
}

// ---------------------------------------------------------------------------------
// Bullet alone: the same arm (wrist held, as with the jacobian orifice), zero torques.

struct Arm {
  Scene s = fig07_like(20.0);
  sim::WorldModel model = sim::build_model(s);
  std::unique_ptr<robot::ApolloSim> sim;
  Arm() {
    robot::ApolloOptions opt;
    opt.wrist_held = true;
    opt.dt = kDt;
    sim = std::make_unique<robot::ApolloSim>(model.kin, model.scene.robot, model.scene.instrument,
                                             model.q0, opt);
  }
};

void BM_bullet_step_actuate(benchmark::State& state) {
  Arm arm;
  const robot::Joints zero = robot::Joints::Zero();
  for (auto _ : state) {
    arm.sim->actuate(zero);
    arm.sim->step();
    benchmark::ClobberMemory();
  }
  state.counters["rtf"] =
      benchmark::Counter(kDt * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_bullet_step_only(benchmark::State& state) {
  Arm arm;
  for (auto _ : state) {
    arm.sim->step();
    benchmark::ClobberMemory();
  }
  state.counters["rtf"] =
      benchmark::Counter(kDt * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// keyhole's sensing arithmetic of a step without Bullet or control: encoders ->
// DH frames -> W, J_r, W-dot, gravity compensation (what sense() and actuate() compute).
void BM_kinematics_sense_actuate(benchmark::State& state) {
  Arm arm;
  robot::Joints q, qd;
  arm.sim->read(q, qd);
  robot::Frames fr;
  std::size_t i = 0;
  for (auto _ : state) {
    q[0] += (i++ & 1) ? 1e-6 : -1e-6;
    robot::forward(arm.model.kin, q, fr);
    const Mat3 Jr = robot::wrist_jacobian(fr);
    Vec3 Wdot = Jr * qd.head<3>();
    Vec3 tau = robot::gravity_compensation(arm.model.kin, fr) + Jr.transpose() * Wdot;
    benchmark::DoNotOptimize(Wdot);
    benchmark::DoNotOptimize(tau);
    benchmark::ClobberMemory();
  }
}

// ---------------------------------------------------------------------------------
// Campaign: 8 fig07-like trials (alternating wrist/tip, 10 mm in 8 directions across
// the insertion axis y), 5 s each at dt 2 ms.

constexpr int kCampaignTrials = 8;

void BM_campaign(benchmark::State& state) {
  Scene s = fig07_like(5.0);
  for (int i = 0; i < kCampaignTrials; ++i) {
    const double th = 2.0 * std::numbers::pi * i / kCampaignTrials;
    const ControllerType type = i % 2 == 0 ? ControllerType::wrist : ControllerType::tip;
    std::string name = "t";
    name += std::to_string(i);  // (not "t" + ...: GCC 12's false -Wrestrict)
    s.trials.push_back(trial(s, name, type,
                             0.010 * Vec3(std::cos(th), 0.0, std::sin(th))));
  }
  campaign_throughput(state, sim::build_model(s));
}

}  // namespace

void campaign_throughput(benchmark::State& state, const sim::WorldModel& model) {
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto results = sim::run_scene(model, threads);
    for (const auto& r : results) {
      if (r.status == sim::Status::diverged) fail(state, "a trial diverged");
    }
    benchmark::DoNotOptimize(results.data());
  }
  state.counters["trials_per_s"] = benchmark::Counter(
      static_cast<double>(model.scene.trials.size()) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

BENCHMARK(BM_sim_step_jacobian_wrist);
BENCHMARK(BM_sim_step_jacobian_tip);
BENCHMARK(BM_sim_step_jacobian_adaptive);
BENCHMARK(BM_sim_step_jacobian_adaptive_tracking);
BENCHMARK(BM_bullet_step_actuate);
BENCHMARK(BM_bullet_step_only);
BENCHMARK(BM_kinematics_sense_actuate);
BENCHMARK(BM_campaign)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace keyhole::bench
