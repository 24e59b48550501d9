// `keyhole interactive`: the urologist's interface of the paper's adjust mode, one
// command per line on stdin; one JSON line per command on stdout from a pipe, short
// text with units and a prompt on a terminal.
#pragma once

#include <memory>
#include <string>

#include "sim/model.hpp"

namespace keyhole::cli {

// Runs the session on stdin until `quit` or the end of input; returns the exit code
// (0). Throws std::invalid_argument for an unknown or external-controller trial.
int interactive(const std::shared_ptr<const sim::WorldModel>& model, const std::string& trial);

}  // namespace keyhole::cli
