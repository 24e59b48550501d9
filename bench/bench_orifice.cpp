// Simulation cost per orifice model: one 1 kHz step of a trial with each
// orifice (jacobian, fulcrum, foam, rectal, fem) and its real-time factor, beside
// Bullet's bare step of the same arm with the wrist free (what the orifice and
// keyhole's stages add); the spring network alone against its node count; and the
// throughput of a foam campaign (the paper's experiment, shortened) on 1 and 2
// threads.
//
// Everything is built in code from default_scene(), so nothing here depends on the
// working directory. Models are built once (statics), so the smoke run, which runs
// every benchmark for one iteration, stays cheap.
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <any>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "orifice/network.hpp"
#include "orifice/orifice.hpp"
#include "robot/apollo.hpp"
#include "robot/kinematics.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"
#include "sim/trial.hpp"

namespace keyhole::bench {


namespace {

constexpr double kStepDt = 0.001;  // 1 kHz, the orifice scenes' step

Mat3 diag(double a, double b, double c) {
  Mat3 m = Mat3::Zero();
  m.diagonal() << a, b, c;
  return m;
}

// default_scene() with the orifice's documented default, as scenes/orifices/*.yaml
// set it up: the fulcrum's lever model or, for the tissue networks, the fulcrum
// guess of eq. 16 as J_hat0, accumulated Broyden increments (at 1 kHz).
Scene orifice_scene(OrificeType type, double duration, double settle) {
  Scene s = default_scene();
  s.name = std::string("bench_") + to_string(type);
  s.seed = 1;
  s.dt = kStepDt;
  s.duration = duration;
  s.settle = type == OrificeType::jacobian ? 0.0 : settle;
  s.orifice = orifice::default_config(type);
  const bool network = type == OrificeType::foam || type == OrificeType::rectal || type == OrificeType::fem;
  s.controller.J_hat0 = network ? diag(-1.2, 1.0, -1.2) : orifice::plant_jacobian(s.orifice);
  s.controller.broyden.increment = Increment::accumulated;
  return s;
}

TrialConfig adjust_trial(const Scene& s, const std::string& name, ControllerType type,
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
// One simulation step per orifice: an adaptive 10 mm move across the insertion axis,
// 10 s, settled 0.5 s in the locked mode before t = 0 (physical orifices). The trial
// is rebuilt (timer paused) when it ends, so every timed iteration is one step.

const std::shared_ptr<const sim::WorldModel>& orifice_model(OrificeType type, bool quasi_static = false) {
  static std::map<std::pair<OrificeType, bool>, std::shared_ptr<const sim::WorldModel>> models;
  auto& m = models[{type, quasi_static}];
  if (!m) {
    Scene s = orifice_scene(type, 10.0, 0.5);
    if (quasi_static) orifice::set(s.orifice, "solver", 1.0);
    s.trials.push_back(adjust_trial(s, "step", ControllerType::adaptive, Vec3(0.010, 0.0, 0.0)));
    m = sim::make_model(s);
  }
  return m;
}

void sim_step(benchmark::State& state, OrificeType type, bool quasi_static = false) {
  const auto& model = orifice_model(type, quasi_static);
  const TrialConfig& cfg = model->scene.trials.front();
  const auto diverged = [&](sim::Trial& trial) {
    const sim::TrialResult r = trial.finish();
    if (r.status != sim::Status::diverged) return false;
    fail(state, "the trial diverged at t = " + std::to_string(r.end_time) + " s: " + r.stop_reason);
    return true;
  };
  auto t = std::make_unique<sim::Trial>(model, cfg);
  if (t->done()) {
    diverged(*t);
    if (!state.error_occurred()) fail(state, "the trial ended while settling");
    return;
  }
  std::int64_t restarts = 0;
  // the tissue solver's work, summed over the trials the benchmark ran (the settle's
  // steps left out)
  double factorizations = 0, iterations = 0, updates = 0;
  const orifice::OrificeState at_start_state = t->snapshot().tissue;
  const bool network = std::any_cast<orifice::NetworkState>(&at_start_state.own) != nullptr;
  const orifice::NetworkState none;
  const orifice::NetworkState& at_start = network ? orifice::network_of(at_start_state) : none;
  const auto add_work = [&](const orifice::OrificeState& os) {
    if (!network) return;
    const orifice::NetworkState& s = orifice::network_of(os);
    factorizations += static_cast<double>(s.factorizations - at_start.factorizations);
    iterations += static_cast<double>(s.iterations - at_start.iterations);
    updates += static_cast<double>(s.updates - at_start.updates);
  };
  for (auto _ : state) {
    if (!t->step()) {  // the last step of a trial is a real step too
      state.PauseTiming();
      if (diverged(*t)) break;
      add_work(t->snapshot().tissue);
      t = std::make_unique<sim::Trial>(model, cfg);
      ++restarts;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(t->tip());
  }
  if (state.error_occurred()) return;
  if (t->done() && diverged(*t)) return;
  // registered with UseRealTime: simulated seconds per wall-clock second
  state.counters["rtf"] = benchmark::Counter(kStepDt * static_cast<double>(state.iterations()),
                                             benchmark::Counter::kIsRate);
  state.counters["restarts"] = static_cast<double>(restarts);
  if (network) {
    add_work(t->snapshot().tissue);
    const double steps = static_cast<double>(state.iterations());
    state.counters["factor_per_step"] = factorizations / steps;
    state.counters["cg_per_step"] = iterations / steps;
    state.counters["updates_per_step"] = updates / steps;
  }
}

// One probe of J during a foam trial (output.probe_dt): six holds of the scene's
// output.probe_hold (1 s by default) from a snapshot of the settled trial. Reported
// per probe, with its cost in simulated seconds.
void BM_probe_foam(benchmark::State& state) {
  const auto& model = orifice_model(OrificeType::foam);
  const TrialConfig& cfg = model->scene.trials.front();
  sim::Trial t(model, cfg);
  if (t.done()) {
    fail(state, "the trial ended while settling");
    return;
  }
  const sim::Snapshot at = t.snapshot();
  for (auto _ : state) {
    const sim::Probe p = sim::measure_jacobian(model, cfg, at);
    benchmark::DoNotOptimize(p.J.data());
  }
  state.counters["simulated_s"] = 6.0 * model->scene.probe_hold;
}

void BM_sim_step_jacobian(benchmark::State& st) { sim_step(st, OrificeType::jacobian); }
void BM_sim_step_fulcrum(benchmark::State& st) { sim_step(st, OrificeType::fulcrum); }
void BM_sim_step_foam(benchmark::State& st) { sim_step(st, OrificeType::foam); }
void BM_sim_step_rectal(benchmark::State& st) { sim_step(st, OrificeType::rectal); }
// the network's quasi-static solver (orifice.network.solver: quasi_static)
void BM_sim_step_foam_quasi_static(benchmark::State& st) { sim_step(st, OrificeType::foam, true); }
// the foam as finite elements (orifice.type: fem) at its shipped element size
void BM_sim_step_fem(benchmark::State& st) { sim_step(st, OrificeType::fem); }

// ---------------------------------------------------------------------------------
// Bullet alone, the arm with its wrist free (as with every physical orifice): the
// gravity torque of q0 held constant plus the joint damping that actuate() adds,
// restarted from q0 at rest every 10 s of simulated time so it stays near the pose.

void BM_bullet_step_free_wrist(benchmark::State& state) {
  const sim::WorldModel& model = *orifice_model(OrificeType::foam);
  robot::ApolloOptions opt;
  opt.wrist_held = false;
  opt.dt = kStepDt;
  robot::ApolloSim arm(model.kin, model.scene.robot, model.scene.instrument, model.q0, opt);
  const robot::Joints hold = robot::gravity_torque_full(model.kin, model.frames0);
  const robot::Joints rest = robot::Joints::Zero();
  constexpr std::int64_t kRestartEvery = 10000;
  std::int64_t k = 0;
  for (auto _ : state) {
    if (++k == kRestartEvery) {
      state.PauseTiming();
      arm.set_state(model.q0, rest);
      k = 0;
      state.ResumeTiming();
    }
    arm.actuate(hold);
    arm.step();
    benchmark::ClobberMemory();
  }
  robot::Joints q, qd;
  arm.read(q, qd);
  if (!q.allFinite()) fail(state, "the arm went non-finite");
  state.counters["rtf"] = benchmark::Counter(kStepDt * static_cast<double>(state.iterations()),
                                             benchmark::Counter::kIsRate);
}

// ---------------------------------------------------------------------------------
// The spring network alone: orifice::step against the node count. A foam network
// (the default section's moduli) with more spokes, more rings and a finer spacing;
// the probe through the whole channel (wall radius 9 mm < probe 11 mm: every wall
// node is in contact), moving 2 mm side to side at 1 Hz.

struct NetworkSize {
  int target;    // about this many nodes (the benchmark's argument)
  int spokes;    // nodes per ring and layer
  int rings;
  double spacing;  // m
};

constexpr std::array<NetworkSize, 5> kNetworkSizes = {{
    {100, 10, 5, 0.005},      // 20 mm channel, the foam default's spacing
    {300, 10, 15, 0.005},     // 70 mm
    {1000, 20, 25, 0.0025},   // 60 mm
    {3000, 30, 50, 0.002},    // 98 mm
    {10000, 50, 100, 0.001},  // 99 mm
}};

struct Network {
  orifice::OrificeModel model;
  std::vector<orifice::Shaft> shafts;  // one period of the probe's motion, a step apart
};

OrificeConfig network_config(const NetworkSize& n) {
  OrificeConfig o = orifice::default_config(OrificeType::foam);
  o.records.resize(1);
  orifice::set_record(o, 0, "length", (n.rings - 1) * n.spacing);
  orifice::set(o, "spokes", n.spokes);
  orifice::set(o, "spacing", n.spacing);
  return o;
}

const Network* network(int target) {
  static std::map<int, std::unique_ptr<Network>> cache;
  auto& net = cache[target];
  if (!net) {
    const NetworkSize* size = nullptr;
    for (const auto& n : kNetworkSizes) {
      if (n.target == target) size = &n;
    }
    if (!size) return nullptr;
    net = std::make_unique<Network>();
    net->model = orifice::build_orifice(network_config(*size));
    // the default robot's shaft: W0 = (0.25, 0, -0.30) along +y, 0.30 m; the channel
    // starts at y = 0.20 and ends before the tip
    constexpr int kPeriod = 1000;  // 1 s at 1 kHz
    for (int i = 0; i < kPeriod; ++i) {
      const double w = 2.0 * std::numbers::pi;  // rad/s
      const double t = i * kStepDt;
      orifice::Shaft sh;
      sh.W = Vec3(0.25 + 0.002 * std::sin(w * t), 0.0, -0.30);
      sh.u = Vec3::UnitY();
      sh.length = 0.30;
      sh.radius = 0.011;
      sh.v_W = Vec3(0.002 * w * std::cos(w * t), 0.0, 0.0);
      net->shafts.push_back(sh);
    }
  }
  return net.get();
}

void BM_network_step(benchmark::State& state) {
  const Network* net = network(static_cast<int>(state.range(0)));
  if (!net) {
    fail(state, "no network of that size");
    return;
  }
  const orifice::OrificeModel& m = net->model;
  const orifice::NetworkModel& nm = orifice::network_of(m);
  orifice::OrificeState os = orifice::initial_state(m);
  orifice::NetworkState* sp = &orifice::network_of(os);
  // the probe is through the channel: at rest it presses on every wall node
  if (orifice::step(m, os, net->shafts[0], kStepDt).contacts != static_cast<int>(nm.wall.size())) {
    fail(state, "the probe does not touch every wall node at rest");
    return;
  }
  os = orifice::initial_state(m);
  sp = &orifice::network_of(os);
  const orifice::NetworkState& s = *sp;
  const std::size_t period = net->shafts.size();
  std::size_t i = 0;
  for (auto _ : state) {
    const orifice::Load load = orifice::step(m, os, net->shafts[i], kStepDt);
    if (++i == period) i = 0;
    benchmark::DoNotOptimize(load);
    benchmark::ClobberMemory();
  }
  if (!s.x.front().allFinite() || !s.x.back().allFinite()) {
    fail(state, "the network went non-finite");
  }
  const double springs = static_cast<double>(nm.springs.size());
  state.counters["nodes"] = static_cast<double>(nm.rest.size());
  state.counters["factorizations"] = static_cast<double>(s.factorizations);
  state.counters["cg_iterations"] = static_cast<double>(s.iterations);
  state.counters["springs"] = springs;
  // kIsRate | kInvert: time / value; the 1e-9 makes it nanoseconds per spring and step
  state.counters["ns_per_spring"] =
      benchmark::Counter(springs * static_cast<double>(state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// ---------------------------------------------------------------------------------
// Campaign throughput of the foam experiment (scenes/paper/experiment.yaml, made
// shorter): 4 trials per controller (tip, adaptive) drawn from seed 2024, each a
// 20 mm move across the insertion axis from a start within +-10 mm, 10 s after a
// 1 s settle, dt 1 ms; each trial also measures J at its start (run_trial).

constexpr int kFoamTrials = 8;

const sim::WorldModel& foam_campaign_model() {
  static const sim::WorldModel model = [] {
    Scene s = orifice_scene(OrificeType::foam, 10.0, 1.0);
    s.name = "bench_experiment";
    s.seed = 2024;
    s.log_dt = 0.02;
    s.campaign.enabled = true;
    s.campaign.trials_per_controller = kFoamTrials / 2;
    s.campaign.controllers = {ControllerType::tip, ControllerType::adaptive};
    s.campaign.distance = 0.020;
    s.campaign.start_box = Vec3(0.010, 0.010, 0.010);
    expand_campaign(s);
    return sim::build_model(s);
  }();
  return model;
}

void BM_campaign_foam(benchmark::State& state) {
  const sim::WorldModel& model = foam_campaign_model();
  if (static_cast<int>(model.scene.trials.size()) != kFoamTrials) {
    fail(state, "the campaign has the wrong number of trials");
    return;
  }
  campaign_throughput(state, model);
}

}  // namespace

BENCHMARK(BM_probe_foam)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_sim_step_jacobian)->UseRealTime();
BENCHMARK(BM_sim_step_fulcrum)->UseRealTime();
BENCHMARK(BM_sim_step_foam)->UseRealTime();
BENCHMARK(BM_sim_step_rectal)->UseRealTime();
BENCHMARK(BM_sim_step_foam_quasi_static)->UseRealTime();
BENCHMARK(BM_sim_step_fem)->UseRealTime();
BENCHMARK(BM_bullet_step_free_wrist)->UseRealTime();
BENCHMARK(BM_network_step)->Arg(100)->Arg(300)->Arg(1000)->Arg(3000)->Arg(10000);
// process CPU time (all threads): CPU / wall time is how many cores the run kept busy
BENCHMARK(BM_campaign_foam)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace keyhole::bench
