// Rendering cost: one 640x480 snapshot of the foam scene, drawn with the
// off-screen renderer and encoded as PNG. Built only where the keyhole_render
// target exists (KEYHOLE_BENCH_RENDER); skipped with an error where no renderer
// starts (no EGL, or KEYHOLE_RENDER=null).
//
// The frame is the one `keyhole run` would draw of a foam trial (render::build_frame
// with the built-in meshes), built once.
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "plot/scene_frame.hpp"
#include "render/frame.hpp"
#include "render/png.hpp"
#include "render/renderer.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"
#include "orifice/orifice.hpp"

namespace keyhole::bench {


namespace {

// The foam scene's frame at t = 0.1 s of a tip move, as `keyhole run` draws it
// (render::build_frame: the link meshes, the probe, the foam jaw, every spring and
// anchor coloured by strain, the markers and the tip's trail), and its camera.
struct Snapshot {
  render::Frame frame;
  render::Camera camera;
};

Snapshot foam_snapshot() {
  Scene s = default_scene();
  s.name = "bench_render";
  s.dt = 0.001;
  s.duration = 0.2;
  s.settle = 0.5;
  s.orifice = orifice::default_config(OrificeType::foam);
  s.controller.J_hat0.diagonal() << -1.2, 1.0, -1.2;
  s.render.enabled = true;
  s.render.times = {0.1};
  s.render.width = 640;
  s.render.height = 480;
  TrialConfig t;
  t.name = "snap";
  t.delta_T = Vec3(0.010, 0.0, 0.0);
  t.controller = s.controller;
  t.controller.type = ControllerType::tip;
  s.trials.push_back(t);
  const auto model_ptr = sim::make_model(s);
  const sim::WorldModel& model = *model_ptr;
  sim::Trial trial(model_ptr, model.scene.trials.front());
  const sim::TrialResult result = trial.finish();
  if (result.captures.empty()) throw std::runtime_error("the trial captured no frame");
  Snapshot snap;
  snap.frame = render::build_frame(model, result, result.captures.front());
  snap.camera = render::scene_camera(model.scene, snap.frame);
  return snap;
}

void BM_snapshot_640x480(benchmark::State& state) {
  std::string why;
  const std::unique_ptr<render::Renderer> renderer = render::make_renderer(&why);
  if (!renderer) {
    state.SkipWithError(("no renderer: " + why).c_str());  // not a failure: no EGL here
    return;
  }
  constexpr int w = 640, h = 480;
  std::vector<std::uint8_t> rgb;
  const std::string path = "/tmp/keyhole_bench_snapshot.png";
  try {
    static const Snapshot snap = foam_snapshot();
    const render::Frame& frame = snap.frame;
    const render::Camera& camera = snap.camera;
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

// A 20 s trial of the paper's plant (a 20 mm adaptive move), captured for a video at
// 30 fps, 640x480: 601 frames.
struct VideoRun {
  std::unique_ptr<sim::WorldModel> model;
  sim::TrialResult result;
};

VideoRun video_run() {
  Scene s = default_scene();
  s.name = "bench_video";
  s.duration = 20.0;
  s.render.enabled = true;
  s.render.width = 640;
  s.render.height = 480;
  s.render.video = VideoConfig{};
  s.render.video->width = 640;
  s.render.video->height = 480;
  TrialConfig t;
  t.name = "video";
  t.delta_T = Vec3(0.020, 0.0, 0.0);
  t.controller = s.controller;
  t.controller.type = ControllerType::adaptive;
  s.trials.push_back(t);
  VideoRun run;
  run.model = std::make_unique<sim::WorldModel>(sim::build_model(s));
  run.result = sim::run_trial(*run.model, run.model->scene.trials.front());
  return run;
}

// The whole video (frames drawn, piped into ffmpeg, H.264 encoded) against drawing
// its frames alone: `ratio` is what encoding adds (the target is at most 2).
void BM_video_20s_640x480(benchmark::State& state) {
  std::string why;
  const std::unique_ptr<render::Renderer> renderer = render::make_renderer(&why);
  if (!renderer) {
    state.SkipWithError(("no renderer: " + why).c_str());
    return;
  }
  try {
    static const VideoRun run = video_run();
    const sim::WorldModel& m = *run.model;
    const Scene& s = m.scene;
    std::vector<std::uint8_t> rgb;
    using clock = std::chrono::steady_clock;
    clock::duration frames_only{}, video{};
    std::size_t frames = 0;
    const render::Frame first = render::build_frame(m, run.result, run.result.captures.front());
    const render::Camera cam = render::scene_camera(s, first);
    renderer->render(first, cam, 640, 480, rgb);  // meshes loaded once
    for (auto _ : state) {
      const auto t0 = clock::now();
      for (const sim::Capture& c : run.result.captures)
        renderer->render(render::build_frame(m, run.result, c), cam, 640, 480, rgb);
      const auto t1 = clock::now();
      frames = render::write_video(*renderer, m, run.result, "/tmp/keyhole_bench_video.mp4");
      video += clock::now() - t1;
      frames_only += t1 - t0;
    }
    const auto sec = [](clock::duration d) { return std::chrono::duration<double>(d).count(); };
    constexpr auto per = benchmark::Counter::kAvgIterations;
    state.counters["frames"] = double(frames);
    state.counters["frames_s"] = benchmark::Counter(sec(frames_only), per);
    state.counters["video_s"] = benchmark::Counter(sec(video), per);
    state.counters["ratio"] = sec(video) / sec(frames_only);
  } catch (const std::exception& e) {
    fail(state, e.what());
    return;
  }
  state.SetLabel(renderer->name());
}

}  // namespace

BENCHMARK(BM_snapshot_640x480)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_video_20s_640x480)->UseRealTime()->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace keyhole::bench
