#include "cli/interactive.hpp"

#include <unistd.h>

#include <iostream>

#include "console/session.hpp"
#include "console/stdin.hpp"

namespace keyhole::cli {

int interactive(const std::shared_ptr<const sim::WorldModel>& model, const std::string& trial) {
  // the clock stands between commands: time passes through step and run (or resume)
  console::Session session(model, trial, true);
  return console::run_stdin(session, STDIN_FILENO, std::cout, ::isatty(STDIN_FILENO) != 0);
}

}  // namespace keyhole::cli
