// The Python package's cost over the C++ step: the same trial (fig08's scene: the
// jacobian plant, the tip law) stepped by C++ directly, by one Python call
// trial.step() per step, and by trial.step(1000). The interpreter is embedded here,
// and the package is imported from the build tree, as a user's script imports it.
#include <pybind11/embed.h>

#include <memory>
#include <string>

#include "bench_common.hpp"
#include "io/scene_file.hpp"
#include "sim/trial.hpp"

namespace py = pybind11;

namespace keyhole::bench {
namespace {

// fig08 for long enough that the trials rarely restart
const std::vector<std::string> kSets = {"time.duration=1000"};
const std::string kScene = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/paper/fig08.yaml";

void BM_python_cpp_step(benchmark::State& state) {
  const auto model = sim::make_model(load_scene(kScene, kSets));
  const TrialConfig& cfg = model->scene.trials[1];  // tip
  auto t = std::make_unique<sim::Trial>(model, cfg);
  for (auto _ : state) {
    if (!t->step()) {
      state.PauseTiming();
      t = std::make_unique<sim::Trial>(model, cfg);
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(t->tip());
  }
}

// The interpreter, started once for the process (pybind11 allows one).
py::module_& keyhole_module() {
  static py::scoped_interpreter interpreter;
  static py::module_ k = [] {
    py::module_::import("sys").attr("path").attr("insert")(0, KEYHOLE_PYTHON_DIR);
    return py::module_::import("keyhole");
  }();
  return k;
}

// A Python function that makes a step `n` steps at a time: the call a user's loop makes.
py::object python_stepper(int n) {
  py::module_& k = keyhole_module();
  py::dict g;
  g["keyhole"] = k;
  g["scene_path"] = kScene;
  g["n"] = n;
  py::exec(R"(
scene = keyhole.load_scene(scene_path, {"time.duration": 1000})
trial = keyhole.Trial(scene, "tip")
def step():
    global trial
    if not trial.step(n):
        trial = keyhole.Trial(scene, "tip")
)", g);
  return g["step"];
}

void BM_python_step(benchmark::State& state) {
  py::object step = python_stepper(1);
  for (auto _ : state) step();
}

void BM_python_step_n1000(benchmark::State& state) {
  py::object step = python_stepper(1000);
  for (auto _ : state) step();
  state.SetItemsProcessed(state.iterations() * 1000);
  // seconds per step as a rate's inverse; counted in 1e-9 steps, it reads in ns
  state.counters["per_step_ns"] = benchmark::Counter(static_cast<double>(state.iterations()) * 1000.0 * 1e-9,
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_python_state(benchmark::State& state) {
  py::module_& k = keyhole_module();
  py::object trial = k.attr("Trial")(k.attr("load_scene")(kScene), "tip");
  for (auto _ : state) benchmark::DoNotOptimize(trial.attr("state").attr("T").ptr());
}

}  // namespace

BENCHMARK(BM_python_cpp_step);
BENCHMARK(BM_python_step);
BENCHMARK(BM_python_step_n1000);
BENCHMARK(BM_python_state);

}  // namespace keyhole::bench
