// The console's stdin transport: lines from a file descriptor (a pipe or a terminal)
// into a Session, its replies out as JSON lines (a pipe) or short text with units and a
// prompt (a terminal).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "console/session.hpp"

namespace keyhole::console {

// Lines from a file descriptor, without blocking when asked not to. A line longer than
// kMaxLineBytes keeps only its first kMaxLineBytes + 1 bytes (enough to refuse it):
// endless input cannot grow memory.
class LineReader {
 public:
  explicit LineReader(int fd) : fd_(fd) {}
  // Waits up to timeout_ms (-1: until input comes) and appends the complete lines read;
  // false once the input has ended (the last, unterminated line is given first).
  bool poll(int timeout_ms, std::vector<std::string>& lines);

 private:
  int fd_;
  std::string partial_;
  bool eof_ = false;
};

// A reply or state line as a person reads it: mm, N, degrees, 4 digits.
std::string text_line(const Json& msg);

// The session's greeting: the scene, the trial, the help (JSON on a pipe).
Json hello_json(const Session& s);

// Runs the console on `fd` until `quit` or the end of input (a pipe's last job runs
// to its end first); `terminal`: prompt, text replies, and any command that changes
// the trial interrupts a run. Returns the exit code (0).
int run_stdin(Session& session, int fd, std::ostream& out, bool terminal);

}  // namespace keyhole::console
