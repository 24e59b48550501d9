// The output folder of `keyhole run` (see docs/outputs.md): which folders --out may
// replace, the staging folder beside it, and the crash-safe swap.
//
// Every keyhole output folder holds its record, run.json (kRunRecordName), and a
// marker file (kMarkerName) that the staging folder gets first. --out may write into
// a folder with a keyhole run.json, or with the marker alone (an output of an older
// keyhole, or a staging folder), or an empty one; anything else (a folder of other
// files, a regular file, a symlink) is refused. Of an earlier output only what its
// run.json lists is replaced: every other file and folder in it is kept (hard-linked
// into the new output before the swap), and a listed file the user changed since
// makes the run refuse, before it starts and again before the swap. In a folder with
// the marker alone (no run.json: an older keyhole's output), the files at paths this
// run writes are taken for keyhole's and replaced; everything else is kept. Outputs are written into a staging folder
// beside the target, named .<name>.keyhole-staging.<pid>.<start>.<random> (pid and
// start time of the writing process), fsynced, and exchanged with the target in one
// rename; the old output, now under the staging name, is then removed. A later run
// removes staging folders of dead processes beside its target, and restores an old
// output that a crash left set aside (the fallback swap, for file systems without
// RENAME_EXCHANGE).
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace keyhole::io {

inline constexpr const char* kMarkerName = ".keyhole-output";
inline constexpr int kMarkerFormat = 1;

// The marker's text: JSON with the format version and what wrote the folder. The same
// in every output, so outputs stay byte-identical run to run.
std::string marker_json();

// Whether `dir` holds a marker that keyhole wrote.
bool has_marker(const std::filesystem::path& dir);

inline constexpr const char* kRunRecordName = "run.json";
inline constexpr long kMaxRunRecordBytes = 64L << 20;
// Whether `dir` holds a run.json that keyhole wrote (a JSON object with its format
// and the keyhole block).
bool has_run_record(const std::filesystem::path& dir);
// has_run_record or has_marker: a folder --out may replace.
bool is_keyhole_output(const std::filesystem::path& dir);

// An --out that must be refused (exit 2, nothing touched).
struct OutputRefused : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The target folder for an --out argument: absolute, normalised, trailing slashes
// meaning the folder itself. Throws OutputRefused when it names no folder (e.g. "/").
std::filesystem::path output_target(const std::string& out);

// Throws OutputRefused unless `target` is absent, an empty folder, or a keyhole output
// (is_keyhole_output; and not a symlink, whatever it points to).
void check_target(const std::filesystem::path& target);

// Test hook (documented in the docs/outputs.md): KEYHOLE_TEST_FAULT_AT=k ends the
// process with _exit(kFaultExit) instead of doing the k-th write, fsync or rename of
// the output phase; KEYHOLE_TEST_NO_EXCHANGE=1 takes the fallback swap. Both are read
// once, when the output phase starts.
inline constexpr int kFaultExit = 86;
class FaultPoint {
 public:
  static FaultPoint from_env();
  FaultPoint() = default;
  FaultPoint(const FaultPoint& o) : at_(o.at_), no_exchange_(o.no_exchange_) {}
  // Counts one operation; does not return when it is the k-th.
  void op();
  bool no_exchange() const { return no_exchange_; }

 private:
  std::int64_t at_ = 0;  // 0: never
  bool no_exchange_ = false;
  std::atomic<std::int64_t> n_{0};
};

// A file written in large buffered writes (each write(2) counts as one operation).
class FileWriter {
 public:
  FileWriter(const std::filesystem::path& path, FaultPoint& faults);
  ~FileWriter();
  FileWriter(const FileWriter&) = delete;
  FileWriter& operator=(const FileWriter&) = delete;
  void append(std::string_view text);
  // Writes what is buffered and closes; throws std::runtime_error on failure.
  void close();

 private:
  void flush();
  std::filesystem::path path_;
  FaultPoint& faults_;
  int fd_ = -1;
  std::string buf_;
};

// The staging folder of one run, beside its target.
class Staging {
 public:
  // Checks the target (OutputRefused), recovers from earlier crashes beside it (see
  // above), then creates the staging folder with its marker. Reads the test hooks.
  explicit Staging(const std::filesystem::path& target);
  // Removes the staging folder unless commit() succeeded.
  ~Staging();
  Staging(const Staging&) = delete;
  Staging& operator=(const Staging&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  const std::filesystem::path& target() const { return target_; }
  FaultPoint& faults() { return faults_; }

  // Writes a file inside the staging folder (`rel` relative to it).
  void write_file(const std::filesystem::path& rel, std::string_view text);

  // fsyncs every file and folder of the staging folder, checks the target again
  // (OutputRefused if it is no longer replaceable: nothing is deleted), swaps it in,
  // fsyncs the parent and removes the old output.
  void commit();

  // Removes the staging folder now (idempotent).
  void discard();

 private:
  // Before the swap: the target's files and folders that keyhole did not write (not
  // in its run.json) get a hard link at the same path in the staging folder, so the
  // swap keeps them. OutputRefused (nothing touched) when this run would write one of
  // them, or when a file keyhole wrote there was changed since.
  void carry_user_files();
  void swap_exchange();
  void swap_fallback(bool target_exists);
  std::filesystem::path target_, parent_, dir_;
  std::string own_;  // this process's pid.start, as in the staging names
  FaultPoint faults_;
  bool done_ = false;
};

}  // namespace keyhole::io
