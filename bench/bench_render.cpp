// Rendering cost (SPEC §11): one 640x480 snapshot of the foam scene, drawn with the
// off-screen renderer and encoded as PNG. Built only where the keyhole_render
// target exists (KEYHOLE_BENCH_RENDER); skipped with an error where no renderer
// starts (no EGL, or KEYHOLE_RENDER=null).
//
// The frame is put together here from a settled foam trial: the six link meshes and
// the probe at the DH frames, the foam jaw around the channel, every spring as a
// segment coloured by strain, markers at W, the tip and the target.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "orifice/orifice.hpp"
#include "render/frame.hpp"
#include "render/png.hpp"
#include "render/renderer.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"

#ifndef KEYHOLE_ASSETS_DIR
#error "KEYHOLE_ASSETS_DIR must name the assets folder"
#endif

namespace keyhole::bench {

void fail(benchmark::State& state, const std::string& why);  // bench_control.cpp

namespace {

render::Frame foam_frame() {
  Scene s = default_scene();
  s.name = "bench_render";
  s.dt = 0.001;
  s.duration = 1.0;
  s.settle = 0.5;
  s.orifice = default_orifice(OrificeType::foam);
  s.controller.J_hat0.diagonal() << -1.2, 1.0, -1.2;
  TrialConfig t;
  t.name = "snap";
  t.delta_T = Vec3(0.010, 0.0, 0.0);
  t.controller = s.controller;
  t.controller.type = ControllerType::tip;
  s.trials.push_back(t);
  const sim::WorldModel model = sim::build_model(s);
  sim::Trial trial(model, model.scene.trials.front());
  for (int i = 0; i < 200 && trial.step(); ++i) {
  }

  const std::string assets = KEYHOLE_ASSETS_DIR;
  render::Frame f;
  const robot::Frames& fr = trial.frames();
  for (int i = 1; i <= 6; ++i) {
    f.meshes.push_back({assets + "/apollo/link" + std::to_string(i) + ".obj", fr.f[i],
                        render::Rgb{0.75f, 0.76f, 0.8f}});
  }
  f.meshes.push_back({assets + "/instrument/probe.obj", fr.f[6], render::Rgb{0.9f, 0.9f, 0.92f}});
  const orifice::OrificeModel& om = model.orifice;
  render::Iso3 jaw = render::Iso3::Identity();
  jaw.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitY(), om.axis).toRotationMatrix();
  jaw.translation() = om.entry + 0.5 * om.channel_length * om.axis;
  f.meshes.push_back({assets + "/orifice/foam_jaw.obj", jaw, render::Rgb{0.85f, 0.7f, 0.45f}});
  const orifice::OrificeState& tissue = trial.tissue();
  for (const orifice::Spring& sp : om.springs) {
    const double e = std::clamp(orifice::strain(om, tissue, sp) * 5.0, -1.0, 1.0);
    const float r = static_cast<float>(0.5 + 0.5 * e), b = static_cast<float>(0.5 - 0.5 * e);
    f.lines.push_back({tissue.x[sp.i], tissue.x[sp.j], render::Rgb{r, 0.3f, b}});
  }
  f.markers.push_back({trial.wrist(), 0.004, render::Rgb{0.2f, 0.8f, 0.3f}});
  f.markers.push_back({trial.tip(), 0.004, render::Rgb{0.9f, 0.2f, 0.2f}});
  f.markers.push_back({model.T0 + t.delta_T, 0.003, render::Rgb{0.95f, 0.75f, 0.1f}});
  return f;
}

void BM_snapshot_640x480(benchmark::State& state) {
  std::string why;
  const std::unique_ptr<render::Renderer> renderer = render::make_renderer(&why);
  if (!renderer) {
    state.SkipWithError(("no renderer: " + why).c_str());  // not a failure: no EGL here
    return;
  }
  static const render::Frame frame = foam_frame();
  const render::Camera camera = render::default_camera(frame);
  constexpr int w = 640, h = 480;
  std::vector<std::uint8_t> rgb;
  const std::string path = "/tmp/keyhole_bench_snapshot.png";
  try {
    renderer->render(frame, camera, w, h, rgb);  // loads and uploads the meshes once
    using clock = std::chrono::steady_clock;
    clock::duration drawing{}, encoding{};
    for (auto _ : state) {
      const auto t0 = clock::now();
      renderer->render(frame, camera, w, h, rgb);
      const auto t1 = clock::now();
      render::write_png(path, w, h, rgb);
      encoding += clock::now() - t1;
      drawing += t1 - t0;
      benchmark::ClobberMemory();
    }
    // the split, wall clock: drawing (and reading back) the frame, and the PNG
    const auto ms = [](clock::duration d) {
      return std::chrono::duration<double, std::milli>(d).count();
    };
    constexpr auto per_frame = benchmark::Counter::kAvgIterations;
    state.counters["render_ms"] = benchmark::Counter(ms(drawing), per_frame);
    state.counters["png_ms"] = benchmark::Counter(ms(encoding), per_frame);
  } catch (const std::exception& e) {
    fail(state, e.what());
    return;
  }
  state.SetLabel(renderer->name());
}

}  // namespace

BENCHMARK(BM_snapshot_640x480)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace keyhole::bench
