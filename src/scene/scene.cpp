#include "scene/scene.hpp"

#include <filesystem>
#include <fstream>
#include <algorithm>
#include <string_view>

namespace keyhole {

namespace {
// Length of the valid UTF-8 sequence at s[i] (2..4), or 0 (RFC 3629: no overlongs,
// no surrogates, nothing past U+10FFFF).
std::size_t utf8_sequence(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c >= 0xE0 && c <= 0xEF) { n = 3; if (c == 0xE0) lo = 0xA0; if (c == 0xED) hi = 0x9F; }
  else if (c >= 0xF0 && c <= 0xF4) { n = 4; if (c == 0xF0) lo = 0x90; if (c == 0xF4) hi = 0x8F; }
  else return 0;
  if (i + n > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  return n;
}
}  // namespace

bool valid_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    if (static_cast<unsigned char>(s[i]) < 0x80) { ++i; continue; }
    const std::size_t n = utf8_sequence(s, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string escape(std::string_view s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x80) {
      if (const std::size_t n = utf8_sequence(s, i)) {
        out.append(s.substr(i, n));
        i += n;
        continue;
      }
    } else if (c >= 0x20 && c != 0x7F) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (c == '\r') out += "\\r";
    else out += std::string("\\x") + hex[c >> 4] + hex[c & 15];
    ++i;
  }
  return out;
}

std::string clip(std::string_view s, std::size_t max) {
  if (s.size() <= max) return std::string(s);
  std::size_t cut = max;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // a continuation byte
  std::string out(s.substr(0, cut));
  out.append("... (").append(std::to_string(s.size())).append(" bytes)");
  return out;
}

std::string Diagnostic::str() const {
  // an override's text is its location: cut as any echo of the user's input
  std::string s = loc.file.rfind("--set ", 0) == 0 ? clip(loc.file, 200) : loc.file;
  // Line 0 means "the whole file" (e.g. it cannot be read): no position to show.
  if (loc.line > 0) s.append(":").append(std::to_string(loc.line)).append(":").append(std::to_string(loc.col));
  s += warning ? ": warning: " : ": error: ";
  if (!path.empty()) s += path + ": ";
  // one diagnostic, one line: what the user wrote may hold newlines or raw bytes
  return escape(s + message);
}

std::string format_diagnostics(const std::vector<Diagnostic>& diags) {
  std::string s;
  const std::size_t shown = std::min(diags.size(), kMaxShownDiagnostics);
  for (std::size_t i = 0; i < shown; ++i) {
    if (!s.empty()) s += '\n';
    s += diags[i].str();
  }
  if (diags.size() > shown)
    s += "\n... and " + std::to_string(diags.size() - shown) + " more errors";
  return s;
}

SceneError::SceneError(std::vector<Diagnostic> diags)
    : std::runtime_error(format_diagnostics(diags)), diags_(std::move(diags)) {}

const char* to_string(OrificeType t) {
  const auto i = static_cast<std::size_t>(t);
  return i < std::size(kOrificeNames) ? kOrificeNames[i] : "?";
}

const char* to_string(ControllerType t) {
  const auto i = static_cast<std::size_t>(t);
  return i < std::size(kControllerNames) ? kControllerNames[i] : "?";
}

const char* to_string(Increment i) {
  switch (i) {
    case Increment::consecutive: return "consecutive";
    case Increment::accumulated: return "accumulated";
  }
  return "?";
}

const char* to_string(SensorType t) {
  const auto i = static_cast<std::size_t>(t);
  return i < std::size(kSensorNames) ? kSensorNames[i] : "?";
}

const char* to_string(EstimatorType e) {
  const auto i = static_cast<std::size_t>(e);
  return i < std::size(kEstimatorNames) ? kEstimatorNames[i] : "?";
}

bool logs_measurements(const Scene& s) {
  if (s.sensors.any() || s.target.type != TargetType::static_target) return true;
  for (const TrialConfig& t : s.trials)
    if (t.target.type != TargetType::static_target) return true;
  return false;
}

const char* to_string(TargetType t) {
  const auto i = static_cast<std::size_t>(t);
  return i < std::size(kTargetNames) ? kTargetNames[i] : "?";
}

const char* to_string(Mode m) {
  switch (m) {
    case Mode::free: return "free";
    case Mode::locked: return "locked";
    case Mode::adjust: return "adjust";
  }
  return "?";
}

std::string read_scene_file(const std::string& path) {
  const auto fail = [&](const std::string& why) {
    throw SceneError({Diagnostic{SourceLoc{path, 0, 0}, "", why}});
  };
  // A directory opens fine as an ifstream on Linux but reads nothing: refuse it here.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail("cannot read scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot read scene file");
  // At most one byte past the cap, so /dev/zero or a huge file ends at once.
  std::string text(kMaxSceneBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) fail("cannot read scene file");
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxSceneBytes)
    fail("scene larger than " + std::to_string(kMaxSceneBytes) + " bytes");
  return text;
}

}  // namespace keyhole

namespace keyhole {

const char* to_string(VideoFormat f) { return f == VideoFormat::gif ? "gif" : "mp4"; }

std::vector<double> video_frame_times(const Scene& scene) {
  std::vector<double> out;
  if (!scene.render.enabled || !scene.render.video) return out;
  const VideoConfig& v = *scene.render.video;
  const double end = v.to >= 0.0 ? std::min(v.to, scene.duration) : scene.duration;
  const double step = v.speed / v.fps;
  // i * step rather than a running sum: no drift over thousands of frames
  for (std::size_t i = 0; out.size() < kMaxVideoFrames; ++i) {
    const double t = v.from + double(i) * step;
    if (t > end + 1e-9) break;
    out.push_back(t);
  }
  return out;
}

}  // namespace keyhole
