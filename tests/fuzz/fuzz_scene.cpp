// Fuzzes scene validation: the input is the scene text, then `--set` overrides,
// separated by NUL bytes (an empty text stands for a small valid scene, so the
// overrides have a tree to land in). Mesh checks are skipped: they read files.
// Any exception but SceneError, any crash, leak or undefined behaviour is a bug, and
// so is a diagnostic that is not one line of UTF-8 or an accepted non-finite value.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "parse/parse.hpp"
#include "orifice/orifice.hpp"

namespace {

const char* const kBase = R"(time: {duration: 0.5, dt: 0.001}
trials:
  - name: a
    delta_T: [0.01, 0, 0]
)";

void require(bool ok) {
  if (!ok) std::abort();
}

void check_scene(const keyhole::Scene& s) {
  require(std::isfinite(s.duration) && std::isfinite(s.dt) && s.dt > 0 && s.duration >= s.dt);
  require(!s.trials.empty() && s.name.size() <= keyhole::kMaxNameLength);
  for (const keyhole::TrialConfig& t : s.trials) {
    require(!t.name.empty() && t.name.size() <= keyhole::kMaxNameLength);
    require(t.delta_T.allFinite() && t.controller.J_hat0.allFinite());
  }
  require(keyhole::orifice::plant_jacobian(s.orifice).allFinite());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > keyhole::kMaxSceneBytes) return 0;  // load_scene refuses these unread
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const std::size_t nul = in.find('\0', start);
    parts.emplace_back(in.substr(start, nul == std::string_view::npos ? std::string_view::npos : nul - start));
    if (nul == std::string_view::npos) break;
    start = nul + 1;
  }
  const std::string text = parts.size() > 1 && parts[0].empty() ? kBase : parts[0];
  const std::vector<std::string> overrides(parts.begin() + 1, parts.end());
  try {
    check_scene(keyhole::parse_scene(text, "fuzz.yaml", overrides, nullptr));
  } catch (const keyhole::SceneError& e) {
    require(!e.diagnostics().empty());
    for (const keyhole::Diagnostic& d : e.diagnostics()) {
      const std::string line = d.str();
      require(line.find('\n') == std::string::npos && keyhole::valid_utf8(line));
    }
    (void)keyhole::format_diagnostics(e.diagnostics());
  }
  return 0;
}
