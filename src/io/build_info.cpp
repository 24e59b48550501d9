#include "io/build_info.hpp"

#include <LinearMath/btScalar.h>

#include <Eigen/Core>

namespace keyhole::io {

BuildInfo build_info() {
  BuildInfo b;
  b.version = kVersion;
  b.commit = kCommit;
  b.dirty = kCommitDirty;
  b.build_type = *kBuildType ? kBuildType : "none";
#if defined(__clang__)
  b.compiler = "clang " __clang_version__;
#elif defined(__GNUC__)
  b.compiler = "gcc " __VERSION__;
#else
  b.compiler = "unknown";
#endif
  // btGetVersion() is 100 x major + minor (e.g. 305 for 3.05)
  const int bv = btGetVersion();
  b.bullet = std::to_string(bv / 100) + "." + (bv % 100 < 10 ? "0" : "") + std::to_string(bv % 100) +
             (sizeof(btScalar) == 8 ? " (double precision)" : " (single precision)");
  b.eigen = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
            std::to_string(EIGEN_MINOR_VERSION);
  return b;
}

std::string version_line() {
  const BuildInfo b = build_info();
  return "keyhole " + b.version + " (commit " + b.commit + (b.dirty ? ", with uncommitted changes" : "") +
         ", " + b.build_type + ")";
}

}  // namespace keyhole::io
