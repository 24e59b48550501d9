// Fuzzes the console's command parser: each input is one line. Any crash, exception
// or undefined behaviour is a bug, and so is a reply field that is not UTF-8 (the
// reply is JSON) or a count past its cap.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "cli/command.hpp"
#include "scene/scene.hpp"

namespace {
void require(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using keyhole::cli::Command;
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const keyhole::cli::ParsedLine p = keyhole::cli::parse_command(line);
  const Command& c = p.cmd;
  require(keyhole::valid_utf8(c.word) && keyhole::valid_utf8(p.error));
  if (!p.error.empty()) return 0;
  require(keyhole::valid_utf8(c.file) && keyhole::valid_utf8(c.mode));
  require(c.steps >= 0 && c.steps <= keyhole::cli::kMaxStepsPerCommand);
  require(std::isfinite(c.seconds) && c.seconds >= 0 && c.seconds <= keyhole::cli::kMaxRunSeconds);
  require(std::isfinite(c.v[0]) && std::isfinite(c.v[1]) && std::isfinite(c.v[2]));
  if (c.kind == Command::Kind::mode) require(c.mode == "free" || c.mode == "locked" || c.mode == "adjust");
  return 0;
}
