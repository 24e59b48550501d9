// Fuzzes the parser of a page's WebSocket text messages (serve/message.cpp): each input
// is one message. Any crash, exception or undefined behaviour is a bug, and so is an
// error without its reason, an id that is neither null, a number nor a string, or a
// field of the reply (which is JSON) that is not UTF-8.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "scene/scene.hpp"
#include "serve/message.hpp"

namespace {
void require(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using keyhole::serve::PageMessage;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const PageMessage m = keyhole::serve::parse_page_message(text);
  require(m.id.is_null() || m.id.is_number() || m.id.is_string());
  // the reply is dumped with replacement, but the id comes back as the page sent it
  (void)m.id.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::strict);
  switch (m.kind) {
    case PageMessage::Kind::error:
      require(!m.error.empty() && keyhole::valid_utf8(m.error) && keyhole::valid_utf8(m.command));
      break;
    case PageMessage::Kind::echo: require(m.error.empty() && m.command.empty()); break;
    case PageMessage::Kind::command:
      require(m.error.empty());
      require(keyhole::valid_utf8(m.line.error) && keyhole::valid_utf8(m.line.cmd.word));
      if (m.line.error.empty()) {
        require(m.line.cmd.kind != keyhole::console::Command::Kind::quit);
        require(m.line.cmd.kind != keyhole::console::Command::Kind::snapshot || m.line.cmd.file.empty());
      }
      break;
  }
  return 0;
}
