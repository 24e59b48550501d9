// run.json, the record of what made an output folder: the inputs (scene file,
// overrides as given, the trials chosen, the shard), the build (version, commit,
// build type, compiler, Bullet and Eigen), the thread count, the date and host, and a
// SHA-256 of every other file in the folder. The other files never depend on the
// date, the host, the thread count or the scene file's path: they are the same
// bytes run to run, and run.json alone says where and when.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "io/output_dir.hpp"
#include "sim/units.hpp"

namespace keyhole::io {

inline constexpr int kRunRecordFormat = 1;
inline constexpr const char* kResolvedName = "scene.resolved.yaml";

struct RunInfo {
  std::string writer = "keyhole run";  // or "keyhole merge"
  std::string scene_file;              // as given on the command line
  std::vector<std::string> overrides;  // --set, as given
  std::vector<std::string> trials;     // --trial, as given; empty: every trial
  std::optional<int> threads;
  std::optional<sim::ShardSpec> shard;  // a shard folder (--shard K/N)
  std::size_t units = 0;                // work units (trials) in this folder
  std::size_t total_units = 0;          // in the whole run
  std::vector<std::string> merged_from;  // keyhole merge: the shard folders
};

// Writes run.json into the staging folder, hashing every file already there.
void stage_run_record(Staging& staging, const RunInfo& info);

// A run.json read back (for merge): the fields merge checks.
struct RunRecord {
  std::filesystem::path dir;
  std::string version, commit;
  std::string resolved_sha256;
  std::vector<std::string> trials;
  std::optional<sim::ShardSpec> shard;
  std::vector<std::string> overrides;
  std::string scene_file;
  // relative path -> SHA-256, every file of the folder but run.json
  std::vector<std::pair<std::string, std::string>> files;
};
// Throws std::runtime_error(why) when `dir` holds no readable keyhole run.json, or one
// whose fields are out of range (a shard's k outside [1, n], n outside [1, kMaxShards],
// a listed path that leaves the folder, a SHA-256 that is not 64 hex digits).
RunRecord read_run_record(const std::filesystem::path& dir);
// The same from run.json's text (dir left empty).
RunRecord parse_run_record(const std::string& text);
inline constexpr int kMaxShards = 100000;  // as --shard K/N accepts

// A path relative to a folder that stays inside it: not empty, not absolute, no "."
// or ".." part, no empty part.
bool safe_relative(const std::string& rel);

}  // namespace keyhole::io
