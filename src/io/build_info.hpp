// What built this keyhole: its version, the git commit it was built from (compiled
// in at build time; "unknown" outside git), the build type, the compiler and the
// versions of the libraries whose numbers the results depend on.
#pragma once

#include <string>

namespace keyhole::io {

// from the generated version_info.cpp
extern const char* const kVersion;
extern const char* const kCommit;
extern const bool kCommitDirty;  // built with uncommitted changes to tracked files
extern const char* const kBuildType;

struct BuildInfo {
  std::string version, commit, build_type, compiler, bullet, eigen;
  bool dirty = false;
};

BuildInfo build_info();

// "keyhole 0.1.0 (commit 1234abcd..., Release)"
std::string version_line();

}  // namespace keyhole::io
