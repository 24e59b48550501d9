// Fuzzes what `keyhole merge` reads from a shard folder: the input is a run.json text,
// then a NUL byte, then the bytes of a results/<trial>.bin. Each is parsed on its own.
// Any exception but std::runtime_error, any crash, leak or undefined behaviour is a
// bug, and so is a record or a result accepted out of range: a shard's k outside
// [1, n], a listed path that leaves the folder, a non-finite number.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "io/record.hpp"
#include "io/results_file.hpp"

namespace {

void require(bool ok) {
  if (!ok) std::abort();
}

void check_record(const keyhole::io::RunRecord& r) {
  if (r.shard) require(r.shard->n >= 1 && r.shard->n <= keyhole::io::kMaxShards && r.shard->k >= 1 && r.shard->k <= r.shard->n);
  for (const auto& [rel, sum] : r.files) require(keyhole::io::safe_relative(rel) && sum.size() == 64);
  require(!r.resolved_sha256.empty());
}

void check_result(const keyhole::sim::TrialResult& t) {
  require(std::isfinite(t.end_time) && t.final_J_hat.allFinite());
  if (t.campaign) require(t.campaign->group >= 0 && t.campaign->index >= 0);
  for (const auto& s : t.log) require(std::isfinite(s.t) && s.W.allFinite() && s.J_hat.allFinite());
  for (const auto& c : t.captures)
    for (const auto& n : c.nodes) require(n.allFinite());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = in.find('\0');
  const std::string record = in.substr(0, nul);
  const std::string result = nul == std::string::npos ? std::string() : in.substr(nul + 1);
  try {
    check_record(keyhole::io::parse_run_record(record));
  } catch (const std::runtime_error&) {
  }
  try {
    check_result(keyhole::io::decode_result(result, "fuzz.bin"));
  } catch (const std::runtime_error&) {
  }
  return 0;
}
