// Fuzzes the console's command parser: each input is one line. Any crash, exception
// or undefined behaviour is a bug, and so is a reply field that is not UTF-8 (the
// reply is JSON) or a count past its cap.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "console/command.hpp"
#include "scene/scene.hpp"

namespace {
void require(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using keyhole::console::Command;
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const keyhole::console::ParsedLine p = keyhole::console::parse_command(line);
  const Command& c = p.cmd;
  require(keyhole::valid_utf8(c.word) && keyhole::valid_utf8(p.error));
  if (!p.error.empty()) return 0;
  require(keyhole::valid_utf8(c.file) && keyhole::valid_utf8(c.name));
  require(c.steps >= 0 && c.steps <= keyhole::console::kMaxStepsPerCommand);
  require(std::isfinite(c.seconds) && c.seconds >= 0 && c.seconds <= keyhole::console::kMaxRunSeconds);
  require(std::isfinite(c.v[0]) && std::isfinite(c.v[1]) && std::isfinite(c.v[2]));
  if (c.kind == Command::Kind::mode) require(c.name == "free" || c.name == "locked" || c.name == "adjust");
  if (c.kind == Command::Kind::run) require(c.every >= 0 && c.every <= keyhole::console::kMaxStepsPerCommand);
  if (c.kind == Command::Kind::speed) require(c.speed >= keyhole::console::kMinSpeed && c.speed <= keyhole::console::kMaxSpeed);
  return 0;
}
