#include "console/command.hpp"

#include <span>

#include <charconv>
#include <cmath>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::console {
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

const std::string& help_text() {
  static const std::string text = [] {
    std::string estimators;
    for (const char* n : kEstimatorNames) estimators += (estimators.empty() ? "" : "|") + std::string(n);
    return "mode free|locked|adjust; target DX DY DZ (m from the start tip); move DX DY DZ (m from the tip); "
           "undo (the target before the last move or target); push FX FY FZ (N at the tip, 0 0 0 releases); step [N]; run SECONDS [every STEPS]; stop; "
           "pause; resume; speed X; reset; trial NAME; controller wrist|tip|adaptive; estimator " +
           estimators + "; state; stats; snapshot [FILE.png]; help; quit";
  }();
  return text;
}

bool read_only(Command::Kind k) {
  using K = Command::Kind;
  return k == K::none || k == K::help || k == K::state || k == K::stats || k == K::snapshot || k == K::control;
}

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
  using K = Command::Kind;
  // a bare command: no arguments
  const auto bare = [&](K k) {
    c.kind = k;
    no_more(0);
  };
  // one of `names` (a null-terminated list)
  const auto one_of = [&](K k, std::span<const char* const> names, const char* what) {
    c.kind = k;
    std::string list;
    for (const char* n : names) {
      if (args >= 1 && t[1] == n) c.name = n;
      list += std::string(list.empty() ? "" : ", ") + n;
    }
    if (args == 0 || c.name.empty()) {
      c.name.clear();
      p.error = std::string("expected ") + what + " (" + list + "), got " + (args ? quoted(t[1]) : "nothing");
    } else {
      no_more(1);
    }
  };
  const auto three = [&](K k) {
    c.kind = k;
    for (std::size_t i = 0; i < 3 && p.error.empty(); ++i) {
      if (i + 1 > args) p.error = "expected 3 numbers";
      else if (!finite_number(t[i + 1], c.v[i])) p.error = "not a finite number: " + quoted(t[i + 1]);
    }
    if (p.error.empty() && args > 3) p.error = "unexpected " + quoted(t[4]) + " after 3 numbers";
  };
  // a whole count in [lo, kMaxStepsPerCommand]
  const auto count = [&](std::string_view tok, std::int64_t lo, const char* what, std::int64_t& out) {
    double n = 0;
    if (!finite_number(tok, n) || n < static_cast<double>(lo))
      p.error = std::string("expected a ") + (lo > 0 ? "positive" : "non-negative") + " number of " + what +
                ", got " + quoted(tok);
    else if (n != std::floor(n))
      p.error = std::string("expected a whole number of ") + what + ", got " + quoted(tok);
    else if (n > static_cast<double>(kMaxStepsPerCommand))
      p.error = "at most " + std::to_string(kMaxStepsPerCommand) + " " + what + " at a time, got " + quoted(tok);
    else
      out = static_cast<std::int64_t>(n);
    return p.error.empty();
  };
  static const char* const kModes[] = {"free", "locked", "adjust"};
  static const char* const kLaws[] = {"wrist", "tip", "adaptive"};
  if (w == "quit" || w == "exit") {
    bare(K::quit);
  } else if (w == "help") {
    bare(K::help);
  } else if (w == "state") {
    bare(K::state);
  } else if (w == "stop") {
    bare(K::stop);
  } else if (w == "reset") {
    bare(K::reset);
  } else if (w == "pause") {
    bare(K::pause);
  } else if (w == "resume") {
    bare(K::resume);
  } else if (w == "control") {
    bare(K::control);
  } else if (w == "stats") {
    bare(K::stats);
  } else if (w == "undo") {
    bare(K::undo);
  } else if (w == "mode") {
    one_of(K::mode, kModes, "a mode");
  } else if (w == "controller") {
    one_of(K::controller, kLaws, "a controller");
  } else if (w == "estimator") {
    one_of(K::estimator, kEstimatorNames, "an estimator");
  } else if (w == "trial") {
    c.kind = K::trial;
    if (args == 0) p.error = "expected a trial's name";
    else if (no_more(1)) c.name = std::string(t[1]);
  } else if (w == "move") {
    three(K::move);
  } else if (w == "target") {
    three(K::target);
  } else if (w == "push") {
    three(K::push);
  } else if (w == "step") {
    c.kind = K::step;
    if (args >= 1) count(t[1], 0, "steps", c.steps);
    if (p.error.empty()) no_more(1);
  } else if (w == "run") {
    c.kind = K::run;
    if (args == 0)
      p.error = "expected SECONDS";
    else if (!finite_number(t[1], c.seconds) || c.seconds < 0)
      p.error = "expected a non-negative number of seconds, got " + quoted(t[1]);
    else if (c.seconds > kMaxRunSeconds)
      p.error = "at most " + std::to_string(static_cast<int>(kMaxRunSeconds)) + " s at a time, got " + quoted(t[1]);
    else if (args >= 2 && t[2] != "every")
      p.error = "unexpected " + quoted(t[2]) + " (run SECONDS [every STEPS])";
    else if (args == 2)
      p.error = "expected STEPS after 'every'";
    else if (args >= 3 && count(t[3], 1, "steps", c.every))
      no_more(3);
  } else if (w == "speed") {
    c.kind = K::speed;
    if (args == 0 || !finite_number(t[1], c.speed) || !(c.speed >= kMinSpeed && c.speed <= kMaxSpeed))
      p.error = "expected a real-time factor in [0.01, 100], got " + (args ? quoted(t[1]) : "nothing");
    else
      no_more(1);
  } else if (w == "snapshot") {
    c.kind = K::snapshot;
    if (args > 1) p.error = "expected at most one FILE.png";
    else if (args == 1) c.file = std::string(t[1]);
  } else {
    p.error = "unknown command";
  }
  return p;
}

}  // namespace keyhole::console
