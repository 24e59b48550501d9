// The physics without the parser, the renderer or the output folder: a Scene built in
// memory from the defaults (the paper's kinematic plant, the default tip controller),
// one 10 mm move of the tip, its convergence time printed. It links keyhole_physics
// alone (tests/physics/test_physics_only.sh checks that and its output); the same
// scene as YAML is scenes/examples/minimal.yaml.
#include <cstdio>

#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"
#include "orifice/orifice.hpp"

int main() {
  keyhole::Scene scene = keyhole::default_scene();
  scene.orifice = keyhole::orifice::default_config(keyhole::OrificeType::jacobian);
  scene.duration = 10.0;  // s

  keyhole::TrialConfig trial;
  trial.name = "move_x";
  trial.delta_T = keyhole::Vec3(0.010, 0, 0);  // m
  // a trial starts from the scene's controller and target, as the parser's do
  trial.controller = scene.controller;
  trial.target = scene.target;
  scene.trials.push_back(trial);

  const auto model = keyhole::sim::make_model(scene);
  const keyhole::sim::TrialResult r = keyhole::sim::run_scene(*model).front();
  if (!r.metrics.convergence_time) {
    std::printf("%s: not converged\n", r.name.c_str());
    return 1;
  }
  std::printf("%s: convergence_time %.6f s\n", r.name.c_str(), *r.metrics.convergence_time);
  return 0;
}
