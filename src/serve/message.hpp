// A page's WebSocket text message, parsed and checked (docs/serve-protocol.md): a
// command line, an echo of a state's frame, or an error reply. It reads no server
// state, so the fuzzer calls it directly (tests/fuzz/fuzz_ws.cpp); the server decides
// what the page's right to control means for a command.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "console/command.hpp"

namespace keyhole::serve {

struct PageMessage {
  enum class Kind { error, echo, command } kind = Kind::error;
  nlohmann::ordered_json id;  // null, a number or a string (error: null when the id itself is bad)
  std::string command;        // error: the command's word, where known
  std::string error;          // error: why, for the reply {"ok": false, ...}
  std::uint64_t frame = 0;    // echo
  console::ParsedLine line;   // command: the parsed line (with its own error when bad)
};

// Never throws; text is any bytes (nlohmann's parser checks UTF-8 and nesting).
PageMessage parse_page_message(std::string_view text);

}  // namespace keyhole::serve
