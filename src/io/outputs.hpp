// Writing a run's outputs (SPEC §6): summary.json and trials/<name>.csv, written
// into a staging folder beside DIR and renamed into place, so DIR is either the
// complete new output or untouched.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sim/trial.hpp"

namespace keyhole::io {

// The summary as JSON text (stable key order, shortest round-trip numbers).
std::string summary_json(const Scene& scene, const std::vector<sim::TrialResult>& results);

// One trial's samples as CSV with the SPEC §6 header.
std::string trial_csv(const sim::TrialResult& r);

// Writes everything to `dir` atomically; throws std::runtime_error on failure and
// leaves no partial folder behind.
void write_outputs(const std::filesystem::path& dir, const Scene& scene,
                   const std::vector<sim::TrialResult>& results);

}  // namespace keyhole::io
