// A scene's run as `keyhole run` writes it (io::execute_run), without snapshots: the
// program that orifice.no_clones builds twice, with the network's AVX2 clones and
// without them (-DKEYHOLE_NO_CLONES), to compare the two runs' files.
//
// usage: orifice_trial SCENE OUT [KEY=VALUE]...   (each KEY=VALUE a --set)
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "io/execute.hpp"
#include "io/scene_file.hpp"
#include "scene/scene.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s SCENE OUT [KEY=VALUE]...\n", argv[0]);
    return 2;
  }
  try {
    const std::vector<std::string> sets(argv + 3, argv + argc);
    keyhole::Scene scene = keyhole::load_scene(argv[1], sets);
    scene.render = keyhole::RenderConfig{};  // the tissue's numbers only: no renderer needed
    keyhole::io::RunRequest req;
    req.scene_path = argv[1];
    req.overrides = sets;
    req.out = argv[2];
    req.writer = "orifice_trial";
    keyhole::io::execute_run(scene, req);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 1;
  }
  return 0;
}
