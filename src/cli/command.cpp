#include "cli/command.hpp"

#include <charconv>
#include <cmath>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::cli {
namespace {

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; };
  while (i < line.size()) {
    while (i < line.size() && space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !space(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

// A finite number written whole ("0.01", "+1", "1e-3"); no locale, no trailing text.
bool finite_number(std::string_view tok, double& v) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  if (tok.empty() || tok[0] == '+') return false;
  const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return r.ec == std::errc() && r.ptr == tok.data() + tok.size() && std::isfinite(v);
}

std::string quoted(std::string_view tok) { return "'" + std::string(tok) + "'"; }

}  // namespace

ParsedLine parse_command(std::string_view line) {
  ParsedLine p;
  Command& c = p.cmd;
  if (line.size() > kMaxLineBytes) {
    c.word = "";
    p.error = "line longer than " + std::to_string(kMaxLineBytes) + " bytes";
    return p;
  }
  // Replies are JSON, which must be UTF-8: refuse the line before echoing any of it.
  if (!valid_utf8(line)) {
    const std::vector<std::string_view> t = split(line);
    c.word = t.empty() ? "" : escape(t[0]);
    p.error = "not valid UTF-8: " + escape(line);
    return p;
  }
  const std::vector<std::string_view> t = split(line);
  if (t.empty() || t[0][0] == '#') return p;  // blank lines and comments
  c.word = std::string(t[0]);
  const std::size_t args = t.size() - 1;
  const auto no_more = [&](std::size_t used) {
    if (args > used) p.error = "unexpected " + quoted(t[used + 1]);
    return p.error.empty();
  };
  const std::string_view w = t[0];
  if (w == "quit" || w == "exit") {
    c.kind = Command::Kind::quit;
  } else if (w == "help") {
    c.kind = Command::Kind::help;
  } else if (w == "state") {
    c.kind = Command::Kind::state;
  } else if (w == "mode") {
    c.kind = Command::Kind::mode;
    if (args == 0 || (t[1] != "free" && t[1] != "locked" && t[1] != "adjust"))
      p.error = "expected free, locked or adjust, got " + (args ? quoted(t[1]) : "nothing");
    else if (no_more(1))
      c.mode = std::string(t[1]);
  } else if (w == "move" || w == "push") {
    c.kind = w == "move" ? Command::Kind::move : Command::Kind::push;
    for (std::size_t i = 0; i < 3 && p.error.empty(); ++i) {
      if (i + 1 > args) p.error = "expected 3 numbers";
      else if (!finite_number(t[i + 1], c.v[i])) p.error = "not a finite number: " + quoted(t[i + 1]);
    }
    if (p.error.empty() && args > 3) p.error = "unexpected " + quoted(t[4]) + " after 3 numbers";
  } else if (w == "step") {
    c.kind = Command::Kind::step;
    double n = 1;
    if (args >= 1) {
      if (!finite_number(t[1], n) || n < 0)
        p.error = "expected a non-negative number of steps, got " + quoted(t[1]);
      else if (n != std::floor(n))
        p.error = "expected a whole number of steps, got " + quoted(t[1]);
      else if (n > static_cast<double>(kMaxStepsPerCommand))
        p.error = "at most " + std::to_string(kMaxStepsPerCommand) + " steps at a time, got " + quoted(t[1]);
    }
    if (p.error.empty() && no_more(1)) c.steps = static_cast<std::int64_t>(n);
  } else if (w == "run") {
    c.kind = Command::Kind::run;
    if (args == 0)
      p.error = "expected SECONDS";
    else if (!finite_number(t[1], c.seconds) || c.seconds < 0)
      p.error = "expected a non-negative number of seconds, got " + quoted(t[1]);
    else if (c.seconds > kMaxRunSeconds)
      p.error = "at most " + std::to_string(static_cast<int>(kMaxRunSeconds)) + " s at a time, got " + quoted(t[1]);
    else
      no_more(1);
  } else if (w == "snapshot") {
    c.kind = Command::Kind::snapshot;
    if (args != 1) p.error = "expected one FILE.png";
    else c.file = std::string(t[1]);
  } else {
    p.error = "unknown command";
  }
  return p;
}

}  // namespace keyhole::cli
