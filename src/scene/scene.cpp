#include "scene/scene.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace keyhole {

std::string Diagnostic::str() const {
  // Line 0 means "the whole file" (e.g. it cannot be read): no position to show.
  std::string s = loc.file;
  if (loc.line > 0) s += ":" + std::to_string(loc.line) + ":" + std::to_string(loc.col);
  s += ": error: ";
  if (!path.empty()) s += path + ": ";
  return s + message;
}

namespace {
std::string join_diagnostics(const std::vector<Diagnostic>& diags) {
  std::string s;
  for (const Diagnostic& d : diags) {
    if (!s.empty()) s += '\n';
    s += d.str();
  }
  return s;
}
}  // namespace

SceneError::SceneError(std::vector<Diagnostic> diags)
    : std::runtime_error(join_diagnostics(diags)), diags_(std::move(diags)) {}

const char* to_string(OrificeType t) {
  switch (t) {
    case OrificeType::jacobian: return "jacobian";
    case OrificeType::fulcrum: return "fulcrum";
    case OrificeType::foam: return "foam";
    case OrificeType::rectal: return "rectal";
  }
  return "?";
}

const char* to_string(ControllerType t) {
  switch (t) {
    case ControllerType::wrist: return "wrist";
    case ControllerType::tip: return "tip";
    case ControllerType::adaptive: return "adaptive";
  }
  return "?";
}

const char* to_string(Increment i) {
  switch (i) {
    case Increment::consecutive: return "consecutive";
    case Increment::accumulated: return "accumulated";
  }
  return "?";
}

const char* to_string(Mode m) {
  switch (m) {
    case Mode::free: return "free";
    case Mode::locked: return "locked";
    case Mode::adjust: return "adjust";
  }
  return "?";
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  const auto fail = [&] {
    throw SceneError({Diagnostic{SourceLoc{path, 0, 0}, "", "cannot read scene file"}});
  };
  // A directory opens fine as an ifstream on Linux but reads nothing: refuse it here.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail();
  std::ifstream in(path, std::ios::binary);
  if (!in) fail();
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail();
  return parse_scene(text.str(), path, overrides);
}

}  // namespace keyhole
