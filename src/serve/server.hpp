// `keyhole serve`: the console's session behind a local HTTP + WebSocket server (Boost.
// Beast), for the page in web/ (see docs/serve-protocol.md). The simulation runs on its
// own thread in real time and streams its state to every page; commands come from the
// pages and from stdin, into the same session.
#pragma once

#include <iosfwd>
#include <memory>
#include <stdexcept>
#include <string>

#include "sim/model.hpp"

namespace keyhole::serve {

struct ServeOptions {
  std::string host = "127.0.0.1";  // an IP address; anything but loopback warns
  int port = 8080;                 // 0: a free port (the URL printed says which)
  std::string trial;               // "" : the scene's start pose
  double speed = 1.0;              // real-time factor, [0.01, 100]
  double rate_hz = 30.0;           // state messages per second, [30, 60]
  std::string web_dir;             // the page's files ("": render::data_dir("web", ...))
  std::string three_dir = "/usr/share/javascript/three";  // Debian's libjs-three
  std::string latency_log;         // "" : none; else the state-to-screen figures, written at exit
  int stdin_fd = 0;                // the console's input (-1: none)
  double reach = 0.02;             // m, how far from the tip a new target may lie, (0, 0.2]
  bool running = false;            // start the clock at once (default: paused at t = 0)
};

// Bad options (host not an IP address, rate or speed out of range): a message for
// `keyhole: error: ...` and exit 2.
struct ServeArgumentError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Serves until SIGINT, SIGTERM or `quit` on stdin; prints the URL (with its token) as
// its first line on `out`, then the console's replies to stdin's commands. Returns 0.
// Throws ServeArgumentError for bad options, std::runtime_error when the port cannot
// be bound.
int serve(const std::shared_ptr<const sim::WorldModel>& model, const ServeOptions& options, std::ostream& out);

}  // namespace keyhole::serve
