// Shared by the simulation tests: load a shipped scene and run it.
#pragma once

#include <string>
#include <vector>

#include "io/scene_file.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/run.hpp"

namespace keyhole::testing {

inline std::string scene_path(const std::string& rel) {
  return std::string(KEYHOLE_SOURCE_DIR) + "/" + rel;
}

inline std::vector<sim::TrialResult> run_file(const std::string& rel,
                                              const std::vector<std::string>& sets = {},
                                              int threads = 1) {
  const Scene s = load_scene(scene_path(rel), sets);
  const sim::WorldModel m = sim::build_model(s);
  return sim::run_scene(m, threads);
}

inline const sim::TrialResult& by_name(const std::vector<sim::TrialResult>& rs, const std::string& n) {
  for (const auto& r : rs)
    if (r.name == n) return r;
  throw std::runtime_error("no trial " + n);
}

}  // namespace keyhole::testing
