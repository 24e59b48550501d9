#include "render/assets.hpp"

#include <cstdlib>
#include <filesystem>

#ifndef KEYHOLE_ASSET_DIR
#define KEYHOLE_ASSET_DIR "assets"
#endif

namespace keyhole::render {

std::string asset_dir() {
  if (const char* env = std::getenv("KEYHOLE_ASSET_DIR"); env && *env) return env;
  return KEYHOLE_ASSET_DIR;
}

std::string builtin_link_mesh(int i) {
  return asset_dir() + "/apollo/link" + std::to_string(i) + ".obj";
}

std::string builtin_instrument_mesh() { return asset_dir() + "/instrument/probe.obj"; }

std::string builtin_orifice_mesh(const std::string& orifice_type) {
  if (orifice_type == "foam") return asset_dir() + "/orifice/block.obj";
  if (orifice_type == "rectal") return asset_dir() + "/orifice/pelvis.obj";
  return {};
}

bool same_mesh(const std::string& path, const std::string& builtin) {
  return !builtin.empty() && std::filesystem::path(path).lexically_normal() ==
                                 std::filesystem::path(builtin).lexically_normal();
}

}  // namespace keyhole::render
