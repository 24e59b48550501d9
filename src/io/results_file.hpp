// A trial's result as a binary file (results/<trial>.bin in a shard folder): every
// field that summary.json, the plots and the snapshots are made from, doubles as their
// exact bits, so a merge rebuilds the same outputs byte for byte. Native byte order
// (the shards of one campaign run on one kind of machine); the header names the
// format and its version, and a file of another version is refused.
#pragma once

#include <filesystem>
#include <string>

#include "sim/trial.hpp"

namespace keyhole::io {

inline constexpr int kResultsFormat = 3;

std::string encode_result(const sim::TrialResult& r);
// Throws std::runtime_error("...: <why>") on a short, foreign or damaged file.
sim::TrialResult decode_result(const std::string& bytes, const std::string& what);

}  // namespace keyhole::io
