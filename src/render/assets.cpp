#include "render/assets.hpp"

#include <cstdlib>
#include <filesystem>

#ifndef KEYHOLE_ASSET_DIR
#define KEYHOLE_ASSET_DIR "assets"
#endif

namespace keyhole::render {

std::string data_dir(const std::string& what, const std::string& source_fallback) {
  // the running program (the Python package sets $KEYHOLE_ASSET_DIR for its own
  // installed share/keyhole: see python/keyhole/__init__.py)
  std::error_code ec;
  std::filesystem::path at = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec || at.empty()) return source_fallback;
  // up to three levels: PREFIX/bin/keyhole
  for (int up = 0; up < 3 && at.has_parent_path() && at != at.parent_path(); ++up) {
    at = at.parent_path();
    const std::filesystem::path candidate = at / "share" / "keyhole" / what;
    if (std::filesystem::is_directory(candidate, ec)) return candidate.string();
  }
  return source_fallback;
}

std::string asset_dir() {
  if (const char* env = std::getenv("KEYHOLE_ASSET_DIR"); env && *env) return env;
  static const std::string dir = data_dir("assets", KEYHOLE_ASSET_DIR);
  return dir;
}

std::string builtin_link_mesh(int i) {
  return asset_dir() + "/apollo/link" + std::to_string(i) + ".obj";
}

std::string builtin_instrument_mesh() { return asset_dir() + "/instrument/probe.obj"; }

std::string builtin_orifice_mesh(const std::string& body) {
  if (body == "foam") return asset_dir() + "/orifice/block.obj";
  if (body == "pelvis") return asset_dir() + "/orifice/pelvis.obj";
  return {};
}

bool same_mesh(const std::string& path, const std::string& builtin) {
  return !builtin.empty() && std::filesystem::path(path).lexically_normal() ==
                                 std::filesystem::path(builtin).lexically_normal();
}

}  // namespace keyhole::render
