#include "io/record.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <chrono>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "robot/apollo.hpp"

#include "io/build_info.hpp"
#include "io/sha256.hpp"

namespace keyhole::io {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

std::string host() {
  char b[256] = {};
  if (gethostname(b, sizeof b - 1) != 0) return "unknown";
  return b;
}

// every regular file under dir but run.json, relative, in byte order of the path
std::vector<std::string> files_under(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.is_symlink()) continue;
    const std::string rel = fs::relative(e.path(), dir).generic_string();
    if (rel != kRunRecordName) out.push_back(rel);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

void stage_run_record(Staging& staging, const RunInfo& info) {
  const BuildInfo b = build_info();
  ordered_json j;
  j["format"] = kRunRecordFormat;
  j["writer"] = info.writer;
  j["keyhole"] = {{"version", b.version},
                  {"commit", b.commit},
                  {"uncommitted_changes", b.dirty},
                  {"build_type", b.build_type},
                  {"compiler", b.compiler}};
  j["libraries"] = {{"bullet", b.bullet}, {"eigen", b.eigen}};
  j["arm_step"] = robot::arm_step_reason(robot::ApolloOptions{});  // every trial's
  j["scene_file"] = info.scene_file;
  j["overrides"] = info.overrides;
  j["trials"] = info.trials.empty() ? ordered_json(nullptr) : ordered_json(info.trials);
  j["threads"] = info.threads ? ordered_json(*info.threads) : ordered_json(nullptr);
  if (info.shard)
    j["shard"] = {{"k", info.shard->k}, {"n", info.shard->n}, {"units", info.units}, {"total_units", info.total_units}};
  else
    j["shard"] = nullptr;
  if (!info.merged_from.empty()) j["merged_from"] = info.merged_from;
  j["units"] = info.units;
  j["started_utc"] = utc_now();
  j["host"] = host();
  ordered_json files = ordered_json::object();
  for (const std::string& rel : files_under(staging.dir())) files[rel] = sha256_file(staging.dir() / rel);
  j["files_sha256"] = std::move(files);
  staging.write_file(kRunRecordName, j.dump(2) + "\n");
}

RunRecord read_run_record(const fs::path& dir) {
  if (!has_run_record(dir)) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw std::runtime_error("not a folder");
    throw std::runtime_error("no keyhole run.json in it");
  }
  std::ifstream f(dir / kRunRecordName);
  std::stringstream ss;
  ss << f.rdbuf();
  RunRecord r = parse_run_record(ss.str());
  r.dir = dir;
  return r;
}

}  // namespace keyhole::io
