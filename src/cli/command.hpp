// The console's command language (`keyhole interactive`, see README), parsed apart
// from the session so that any line, however hostile, gives a command or an error
// message and never an exception: the fuzzer calls parse_command directly.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace keyhole::cli {

// Caps on one command, so no line can stall the session or grow its memory without
// bound (see README, "Reliability").
inline constexpr std::int64_t kMaxStepsPerCommand = 1'000'000;  // `step N`, `run S` / dt
inline constexpr double kMaxRunSeconds = 600;                   // `run S` (real time)
inline constexpr std::size_t kMaxLineBytes = 4096;

struct Command {
  enum class Kind { none, quit, help, state, mode, move, push, step, run, snapshot };
  Kind kind = Kind::none;  // none: a blank line or a comment, nothing to answer
  std::string word;        // the command as written (valid UTF-8), for the reply
  std::string mode;        // mode: free, locked or adjust
  double v[3] = {0, 0, 0};  // move: dT (m); push: F (N)
  std::int64_t steps = 1;  // step
  double seconds = 0;      // run
  std::string file;        // snapshot
};

struct ParsedLine {
  Command cmd;
  std::string error;  // non-empty: reply {"ok":false,"command":cmd.word,"error":error}
};

ParsedLine parse_command(std::string_view line);

}  // namespace keyhole::cli
