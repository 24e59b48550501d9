// keyhole_dump_view SCENE DIR [SECONDS]: the page's drawing data of a trial without
// the server, for developing the page and measuring the messages: DIR/scene.json
// (the scene message) and DIR/states.jsonl (a state message's view at 30 Hz while the
// tip moves 10 mm in x in adjust mode). Prints the messages' sizes.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "io/scene_file.hpp"
#include "scene/scene.hpp"
#include "serve/view.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"

int main(int argc, char** argv) {
  using namespace keyhole;
  if (argc < 3) {
    std::cerr << "usage: keyhole_dump_view SCENE DIR [SECONDS]\n";
    return 2;
  }
  try {
    const Scene s = load_scene(argv[1]);
    const double seconds = argc > 3 ? std::stod(argv[3]) : 2.0;
    const auto model = sim::make_model(s);
    TrialConfig cfg;
    cfg.name = "dump";
    cfg.mode = Mode::locked;
    cfg.controller = s.controller;
    sim::Trial trial(model, cfg);
    trial.unlimited();
    std::filesystem::create_directories(argv[2]);
    const std::string scene = serve::scene_json(trial);
    std::ofstream(std::filesystem::path(argv[2]) / "scene.json") << scene << "\n";
    trial.set_mode(Mode::adjust);
    trial.command(Vec3(0.01, 0, 0));
    std::ofstream states(std::filesystem::path(argv[2]) / "states.jsonl");
    const auto every = static_cast<long>(std::lround(1.0 / 30.0 / s.dt));
    std::size_t bytes = 0, n = 0;
    std::string msg;
    for (long k = 0; k * s.dt < seconds && !trial.done(); ++k) {
      trial.step();
      if (k % every) continue;
      msg = "{\"type\":\"state\",\"t\":" + std::to_string(trial.time()) + ",";
      serve::append_view(trial, msg);
      msg += "}";
      states << msg << "\n";
      bytes += msg.size();
      ++n;
    }
    std::printf("scene: %zu bytes; %zu states, %.0f bytes each on average\n", scene.size(), n,
                n ? double(bytes) / double(n) : 0.0);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "keyhole_dump_view: " << e.what() << "\n";
    return 1;
  }
}
