// Writing a run's outputs (SPEC §6): summary.json and trials/<name>.csv, written
// into a staging folder beside DIR and renamed into place, so DIR is either the
// complete new output or untouched.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim/trial.hpp"

namespace keyhole::render {
class Renderer;
}
namespace keyhole::sim {
struct WorldModel;
}

namespace keyhole::io {

// The summary as JSON text (stable key order, shortest round-trip numbers).
std::string summary_json(const Scene& scene, const std::vector<sim::TrialResult>& results);

// One trial's samples as CSV: the SPEC §6 columns, then q_1..q_6 (rad), e_axial and
// e_lateral (m), then Jp_00..Jp_22 when the trial probed J (output.probe_dt).
std::string trial_csv(const sim::TrialResult& r);
// Its header line and one row (each ending in a newline), for writing row by row.
std::string trial_csv_header(bool probed);
void trial_csv_row(std::string& out, const sim::Sample& s, bool probed);

// `keyhole probe` output: {"J_measured", "W", "T", "pivot"}.
std::string probe_json(const sim::Probe& p);

// Writes a file through a temporary beside it and a rename.
void write_text_atomic(const std::filesystem::path& path, const std::string& text);

// What write_outputs may reuse and what it reports beyond its warnings.
struct OutputOptions {
  // for snapshots: a renderer (else one is made when the scene has `render:`) and the
  // world model of the run (else one is built from the scene)
  render::Renderer* renderer = nullptr;
  const sim::WorldModel* model = nullptr;
  std::size_t* snapshots_written = nullptr;  // set to the number of PNGs in snapshots/
};

// Throws std::runtime_error("rendering unavailable: <why>") unless a renderer
// starts; used before a run of a scene with `render:` so nobody waits for nothing.
std::unique_ptr<render::Renderer> require_renderer();

// Writes everything to `dir` atomically (summary, trial CSVs, plots, and the
// snapshots when the scene has `render:`); throws std::runtime_error on failure and
// leaves no partial folder behind (nothing at all when rendering is unavailable).
// Returns warnings that do not fail the run (e.g. no plotting tool).
std::vector<std::string> write_outputs(const std::filesystem::path& dir, const Scene& scene,
                                       const std::vector<sim::TrialResult>& results,
                                       const OutputOptions& options = {});

}  // namespace keyhole::io
