// Writing a run's outputs: summary.json and trials/<name>.csv, written
// into a staging folder beside DIR and renamed into place, so DIR is either the
// complete new output or untouched.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "io/output_dir.hpp"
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

// The trial CSV: its header line and one row per Sample, the one place
// that defines the columns (the streamed files, trial_csv and the size estimate use
// it): the original columns, then q_1..q_6 (rad), e_axial and e_lateral (m), then
// Jp_00..Jp_22 when the trial probes J (output.probe_dt), then the measured Wm_*,
// Tm_* when the scene has sensors.
std::string csv_header(bool probed, bool measured = false);
void append_csv_row(std::string& out, const sim::Sample& s, bool probed, bool measured = false);
// Columns of a row, and an upper bound on the bytes of one row (shortest round-trip
// doubles are at most 24 characters, plus the separator).
std::size_t csv_columns(bool probed, bool measured = false);
inline std::size_t csv_row_bytes_max(bool probed, bool measured = false) {
  return csv_columns(probed, measured) * 25;
}

// One trial's samples (its whole log) as CSV.
std::string trial_csv(const sim::TrialResult& r);
// Its header line and one row (each ending in a newline), for writing row by row.

class FileWriter;
// Streams a trial's rows into a CSV file as the trial runs (buffered writes).
class CsvSink : public sim::SampleSink {
 public:
  CsvSink(const std::filesystem::path& path, FaultPoint& faults, bool probed, bool measured = false);
  ~CsvSink() override;
  void write(const sim::Sample& s) override;
  void close();

 private:
  std::unique_ptr<FileWriter> file_;
  std::string row_;
  bool probed_ = false;
  bool measured_ = false;
};

// `keyhole probe` output: {"J_measured", "W", "T", "pivot"}.
std::string probe_json(const sim::Probe& p);

// Writes a file through a temporary beside it (unique to the process) and a rename.
void write_text_atomic(const std::filesystem::path& path, const std::string& text);

// What write_outputs may reuse and what it reports beyond its warnings.
struct OutputOptions {
  // for snapshots: a renderer (else one is made when the scene has `render:`) and the
  // world model of the run (else one is built from the scene)
  render::Renderer* renderer = nullptr;
  const sim::WorldModel* model = nullptr;
  std::size_t* snapshots_written = nullptr;  // set to the number of PNGs in snapshots/
  std::string gnuplot = "gnuplot";  // the plotter (empty: write the .gp and .dat only)
};

// Throws std::runtime_error("rendering unavailable: <why>") unless a renderer
// starts; used before a run of a scene with `render:` so nobody waits for nothing.
std::unique_ptr<render::Renderer> require_renderer();

// Writes what the trials' sinks did not (summary, plots, snapshots) into the staging
// folder; the caller commits it. With `with_csv`, also trials/<name>.csv from each
// result's log.
// `rel`: the subfolder of the staging folder to write into (a sweep's variant).
std::vector<std::string> stage_outputs(Staging& staging, const Scene& scene,
                                       const std::vector<sim::TrialResult>& results,
                                       const OutputOptions& options, bool with_csv,
                                       const std::filesystem::path& rel = {});

// Writes everything to `dir` atomically (summary, trial CSVs, plots, and the
// snapshots when the scene has `render:`); throws std::runtime_error on failure and
// leaves no partial folder behind (nothing at all when rendering is unavailable).
// Returns warnings that do not fail the run (e.g. no plotting tool).
std::vector<std::string> write_outputs(const std::filesystem::path& dir, const Scene& scene,
                                       const std::vector<sim::TrialResult>& results,
                                       const OutputOptions& options = {});

}  // namespace keyhole::io
