// The page's per-frame drawing data (serve::append_view from a live trial: its
// capture, the snapshot's frame, the JSON): what `keyhole serve` spends per state
// message and connection-independent frame, for the foam jaw's spring network and
// the kinematic plant, with the message's size.
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <memory>
#include <string>

#include "scene/scene.hpp"
#include "serve/view.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::bench {

namespace {

void view(benchmark::State& state, OrificeType type) {
  Scene s = default_scene();
  s.orifice = orifice::default_config(type);
  s.settle = 0.05;
  static std::shared_ptr<const sim::WorldModel> models[8];
  auto& model = models[static_cast<int>(type)];
  if (!model) model = sim::make_model(s);
  TrialConfig cfg;
  cfg.name = "view";
  cfg.mode = Mode::locked;
  cfg.controller = s.controller;
  sim::Trial trial(model, cfg);
  trial.unlimited();
  trial.set_mode(Mode::adjust);
  trial.command(Vec3(0.01, 0, 0));
  for (int i = 0; i < 50; ++i) trial.step();
  std::string msg;
  for (auto _ : state) {
    msg.clear();
    serve::append_view(trial, msg);
    benchmark::DoNotOptimize(msg.data());
  }
  state.counters["bytes"] = static_cast<double>(msg.size());
}

void BM_view_foam(benchmark::State& state) { view(state, OrificeType::foam); }
void BM_view_jacobian(benchmark::State& state) { view(state, OrificeType::jacobian); }

}  // namespace

BENCHMARK(BM_view_foam)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_view_jacobian)->Unit(benchmark::kMicrosecond);

}  // namespace keyhole::bench
