#include "console/stdin.hpp"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <thread>

namespace keyhole::console {

bool LineReader::poll(int timeout_ms, std::vector<std::string>& lines) {
  if (eof_) return false;
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, timeout_ms);
  if (r < 0 && errno == EINTR) return true;
  if (r <= 0) return r == 0;
  char buf[65536];
  const ssize_t n = ::read(fd_, buf, sizeof buf);
  if (n < 0) return errno == EINTR || errno == EAGAIN;
  if (n == 0) {
    eof_ = true;
    if (!partial_.empty()) lines.push_back(std::move(partial_));
    partial_.clear();
    return false;
  }
  for (ssize_t i = 0; i < n; ++i) {
    if (buf[i] == '\n') {
      lines.push_back(std::move(partial_));
      partial_.clear();
    } else if (partial_.size() <= kMaxLineBytes) {
      partial_ += buf[i];
    }
  }
  return true;
}

namespace {

std::string num(double v, const char* fmt = "%.4g") {
  char b[32];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

// [x, y, z] in m as "x y z mm"
std::string mm3(const Json& v) {
  if (!v.is_array() || v.size() != 3) return "-";
  return num(v[0].get<double>() * 1e3, "%.2f") + " " + num(v[1].get<double>() * 1e3, "%.2f") + " " +
         num(v[2].get<double>() * 1e3, "%.2f") + " mm";
}

std::string state_text(const Json& s) {
  std::string out = "t " + num(s["t"].get<double>(), "%.3f") + " s  " + s["mode"].get<std::string>();
  if (!s["e_mm"].is_null()) out += "  e " + num(s["e_mm"].get<double>(), "%.3f") + " mm";
  out += "  T " + mm3(s["T"]);
  if (!s["T_d"].is_null()) out += "  T_d " + mm3(s["T_d"]);
  const Json& F = s["F"];
  const double f = std::sqrt(F[0].get<double>() * F[0].get<double>() + F[1].get<double>() * F[1].get<double>() +
                             F[2].get<double>() * F[2].get<double>());
  out += "  |F| " + num(f, "%.3f") + " N  q";
  for (const auto& q : s["q"]) out += " " + num(q.get<double>() * 180.0 / M_PI, "%.1f");
  out += " deg";
  if (s.value("converged", false)) out += "  converged";
  if (s.value("speed", 1.0) != 1.0) out += "  x" + num(s["speed"].get<double>(), "%.3g");
  if (s.contains("stopped")) out += "\n  STOPPED: " + s["stopped"].get<std::string>() + " ('reset' restarts)";
  return out;
}

}  // namespace

std::string text_line(const Json& m) {
  if (m.contains("event")) return "  " + state_text(m["state"]);
  if (m.contains("ready")) {
    return "keyhole: scene " + m["ready"].get<std::string>() + ", trial " + m["trial"].get<std::string>() +
           " ('help' lists the commands, 'quit' ends)\n" + state_text(m["state"]);
  }
  const std::string word = m.value("command", "");
  if (!m.value("ok", false)) {
    std::string out = "error: " + (word.empty() ? "" : word + ": ") + m.value("error", "");
    if (m.contains("state")) out += "\n" + state_text(m["state"]);
    return out;
  }
  if (m.contains("help")) {
    std::string h = m["help"].get<std::string>(), out = "commands:";
    std::size_t at = 0;
    while (at < h.size()) {
      const std::size_t semi = h.find("; ", at);
      out += "\n  " + h.substr(at, semi == std::string::npos ? std::string::npos : semi - at);
      at = semi == std::string::npos ? h.size() : semi + 2;
    }
    return out;
  }
  if (m.contains("stats")) {
    const Json& s = m["stats"];
    return "t " + num(s["t"].get<double>(), "%.3f") + " s, " + std::to_string(s["steps"].get<long long>()) +
           " steps, real-time factor " + num(s["real_time_factor"].get<double>(), "%.3f") + ", compute " +
           num(s["compute_per_sim_s"].get<double>(), "%.3f") + " s per simulated s";
  }
  if (m.contains("file")) return "wrote " + m["file"].get<std::string>();
  if (m.contains("png")) return "snapshot: " + std::to_string(m["png"].get<std::string>().size()) + " base64 bytes";
  std::string out = word == "quit" || word == "exit" ? "bye" : "ok";
  if (m.value("interrupted", false)) out = word + " interrupted after " + std::to_string(m.value("steps", 0)) + " steps";
  if (m.contains("note")) out += " (" + m["note"].get<std::string>() + ")";
  if (m.contains("state")) out += "\n" + state_text(m["state"]);
  return out;
}

Json hello_json(const Session& s) {
  Json j;
  j["ok"] = true;
  j["ready"] = s.model().scene.name;
  j["trial"] = s.trial_name();
  j["help"] = help_text();
  j["state"] = s.state_json();
  return j;
}

int run_stdin(Session& s, int fd, std::ostream& out, bool terminal) {
  const Order order = terminal ? Order::interrupting : Order::ordered;
  const auto emit = [&](const Json& m) {
    out << (terminal ? text_line(m) : m.dump()) << "\n";
  };
  const char* prompt = "keyhole> ";
  emit(hello_json(s));
  if (terminal) out << prompt;
  out << std::flush;
  LineReader reader(fd);
  std::vector<std::string> lines;
  std::vector<Event> events;
  bool open = true;
  auto last = std::chrono::steady_clock::now();
  while (!s.quit()) {
    // at the end of input a pipe's queued lines and its last job still run, in order;
    // a resumed clock stops with it
    if (!open && !s.waiting()) break;
    // a step job runs flat out between reads, the clock in 2 ms slices
    const int timeout = s.idle() ? -1 : s.stepping() ? 0 : 2;
    lines.clear();
    if (open) open = reader.poll(timeout, lines);
    else if (!s.stepping()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    for (const auto& l : lines) {
      s.submit(0, order, Right::control, nullptr, l, events);
      if (s.quit()) break;
    }
    const auto now = std::chrono::steady_clock::now();
    if (!s.quit()) s.advance(std::chrono::duration<double>(now - last).count(), events);
    last = now;
    for (const auto& e : events) emit(e.msg);
    if (terminal && !events.empty() && !s.busy() && !s.quit()) out << prompt;
    if (!events.empty()) out << std::flush;
    events.clear();
  }
  out << std::flush;
  return 0;
}

}  // namespace keyhole::console
