// Reading a run.json back (keyhole merge): every field is input, range-checked here.
#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "io/record.hpp"
#include "scene/scene.hpp"

namespace keyhole::io {

namespace {

// An integer field of run.json, not a float or a number past int's range.
std::int64_t small_int(const nlohmann::json& v, const char* what) {
  if (!v.is_number_integer()) throw std::runtime_error(std::string("run.json is damaged: ") + what + " is not an integer");
  if (v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(INT32_MAX))
    throw std::runtime_error(std::string("run.json is damaged: ") + what + " is out of range");
  const std::int64_t x = v.get<std::int64_t>();
  if (x < INT32_MIN || x > INT32_MAX) throw std::runtime_error(std::string("run.json is damaged: ") + what + " is out of range");
  return x;
}

}  // namespace

bool safe_relative(const std::string& rel) {
  if (rel.empty() || rel.size() > 4096 || rel.front() == '/' || rel.find('\0') != std::string::npos) return false;
  std::size_t start = 0;
  while (start <= rel.size()) {
    const std::size_t slash = std::min(rel.find('/', start), rel.size());
    const std::string part = rel.substr(start, slash - start);
    if (part.empty() || part == "." || part == "..") return false;
    start = slash + 1;
  }
  return true;
}

RunRecord parse_run_record(const std::string& text) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object()) throw std::runtime_error("run.json is damaged: not a JSON object");
  RunRecord r;
  try {
    if (const std::int64_t format = small_int(j.at("format"), "format"); format != kRunRecordFormat)
      throw std::runtime_error("run.json format " + std::to_string(format) + ", this keyhole reads format " +
                               std::to_string(kRunRecordFormat));
    r.version = j.at("keyhole").at("version").get<std::string>();
    r.commit = j.at("keyhole").at("commit").get<std::string>();
    r.scene_file = j.at("scene_file").get<std::string>();
    r.overrides = j.at("overrides").get<std::vector<std::string>>();
    if (!j.at("trials").is_null()) r.trials = j.at("trials").get<std::vector<std::string>>();
    if (!j.at("shard").is_null()) {
      // read from a file: a shard's k and n index the merge's tables
      const auto& sj = j["shard"];
      const std::int64_t n = small_int(sj.at("n"), "shard.n"), k = small_int(sj.at("k"), "shard.k");
      if (n < 1 || n > kMaxShards)
        throw std::runtime_error("run.json is damaged: shard.n " + std::to_string(n) + " is not in [1, " +
                                 std::to_string(kMaxShards) + "]");
      if (k < 1 || k > n)
        throw std::runtime_error("run.json is damaged: shard.k " + std::to_string(k) + " is not in [1, " +
                                 std::to_string(n) + "]");
      r.shard = sim::ShardSpec{static_cast<int>(k), static_cast<int>(n)};
    }
    for (const auto& [k, v] : j.at("files_sha256").items()) {
      const std::string sum = v.get<std::string>();
      if (!safe_relative(k))
        throw std::runtime_error("run.json is damaged: files_sha256 names '" + clip(k) +
                                 "', not a path inside the folder");
      if (sum.size() != 64 || !std::all_of(sum.begin(), sum.end(), [](char c) {
            return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
          }))
        throw std::runtime_error("run.json is damaged: the SHA-256 of " + clip(k) + " is not 64 hex digits");
      r.files.emplace_back(k, sum);
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("run.json is damaged: ") + e.what());
  }
  for (const auto& [k, v] : r.files)
    if (k == kResolvedName) r.resolved_sha256 = v;
  if (r.resolved_sha256.empty()) throw std::runtime_error(std::string("run.json lists no ") + kResolvedName);
  return r;
}

}  // namespace keyhole::io
