#include "serve/message.hpp"

namespace keyhole::serve {

PageMessage parse_page_message(std::string_view text) {
  using Json = nlohmann::ordered_json;
  PageMessage m;
  const auto refuse = [&](const std::string& why) {
    m.kind = PageMessage::Kind::error;
    m.error = why;
    return m;
  };
  const Json msg = Json::parse(text.begin(), text.end(), nullptr, false);
  if (msg.is_discarded()) return refuse("not JSON");
  if (!msg.is_object()) return refuse("expected a JSON object {\"id\": n, \"cmd\": \"...\"}");
  if (msg.contains("id")) {
    const Json& id = msg["id"];
    if (!id.is_number() && !id.is_string()) return refuse("id: expected a number or a string");
    m.id = id;
  }
  for (const auto& [k, v] : msg.items())
    if (k != "id" && k != "cmd" && k != "echo") return refuse("unknown key '" + k + "' (id, cmd, echo)");
  const bool has_cmd = msg.contains("cmd"), has_echo = msg.contains("echo");
  if (has_cmd == has_echo) return refuse("expected one of cmd (a command line) or echo (a frame)");
  if (has_echo) {
    const Json& f = msg["echo"];
    if (!f.is_number_unsigned()) return refuse("echo: expected a frame number");
    m.kind = PageMessage::Kind::echo;
    m.frame = f.get<std::uint64_t>();
    return m;
  }
  const Json& c = msg["cmd"];
  if (!c.is_string()) return refuse("cmd: expected a string");
  m.line = console::parse_command(c.get_ref<const std::string&>());
  using K = console::Command::Kind;
  if (m.line.error.empty()) {
    m.command = m.line.cmd.word;
    if (m.line.cmd.kind == K::quit) return refuse("a page cannot stop the server: close the page");
    if (m.line.cmd.kind == K::snapshot && !m.line.cmd.file.empty())
      return refuse("a page cannot write files: 'snapshot' alone replies with the PNG");
  }
  m.kind = PageMessage::Kind::command;
  return m;
}

}  // namespace keyhole::serve
