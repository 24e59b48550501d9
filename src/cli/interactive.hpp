// `keyhole interactive`: the urologist's interface of the paper's adjust
// mode, one command per line on stdin, one JSON line per command on stdout.
#pragma once

#include <iosfwd>

#include "sim/model.hpp"

namespace keyhole::cli {

// Runs the session until `quit` or the end of input; returns the exit code (0).
int interactive(const std::shared_ptr<const sim::WorldModel>& model, const TrialConfig& cfg, std::istream& in,
                std::ostream& out);

}  // namespace keyhole::cli
