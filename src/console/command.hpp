// The console's command language (`keyhole interactive`, `keyhole serve`, see docs/console.md),
// parsed apart from the session so that any line, however hostile, gives a command or
// an error message and never an exception: the fuzzer calls parse_command directly.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace keyhole::console {

// Caps on one command, so no line can stall the session or grow its memory without
// bound (see docs/reliability.md).
inline constexpr std::int64_t kMaxStepsPerCommand = 1'000'000;  // `step N`, `run S` / dt
inline constexpr double kMaxRunSeconds = 600;                   // `run S` (real time)
inline constexpr std::size_t kMaxLineBytes = 4096;
inline constexpr double kMaxSpeed = 100;  // `speed X`, real-time factor
inline constexpr double kMinSpeed = 0.01;

struct Command {
  enum class Kind {
    none, quit, help, state, mode, move, target, push, step, run, stop, reset, pause, resume,
    speed, trial, controller, estimator, snapshot, control, stats, undo
  };
  Kind kind = Kind::none;  // none: a blank line or a comment, nothing to answer
  std::string word;        // the command as written (valid UTF-8), for the reply
  std::string name;        // mode: free|locked|adjust; trial, controller, estimator: the name
  double v[3] = {0, 0, 0};  // move, target: m; push: N
  std::int64_t steps = 1;  // step
  double seconds = 0;      // run
  std::int64_t every = 0;  // run ... every N: a state line every N steps (0: none)
  double speed = 1;        // speed
  std::string file;        // snapshot (empty: the PNG in the reply)
};

// Reads the trial and changes nothing: never interrupts a run, open to watchers.
bool read_only(Command::Kind k);

struct ParsedLine {
  Command cmd;
  std::string error;  // non-empty: reply {"ok":false,"command":cmd.word,"error":error}
};

ParsedLine parse_command(std::string_view line);

// One line per command, for `help`.
const std::string& help_text();

}  // namespace keyhole::console
