// A small YAML document tree that remembers where every node came from, so scene
// validation can report `FILE:LINE:COL` for any value, and `--set` overrides can
// splice in nodes that carry their own origin. Built from yaml-cpp's event parser,
// which is used for syntax only.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.hpp"

namespace keyhole::scene {

struct SEntry;

struct SNode {
  enum class Kind { null, scalar, sequence, map };

  Kind kind = Kind::null;
  std::string text;             // scalar: the text as written (quotes removed)
  bool plain = true;            // scalar: unquoted and untagged (only these are numbers)
  std::vector<SNode> items;     // sequence
  std::vector<SEntry> entries;  // map, in file order, keys unique
  SourceLoc loc;                // where the node starts

  bool is_null() const { return kind == Kind::null; }
  bool is_scalar() const { return kind == Kind::scalar; }
  bool is_sequence() const { return kind == Kind::sequence; }
  bool is_map() const { return kind == Kind::map; }

  // Map lookup; nullptr when absent or when this is not a map.
  const SNode* find(std::string_view key) const;
  SNode* find(std::string_view key);
};

struct SEntry {
  std::string key;
  SourceLoc key_loc;  // the key's own position (unknown-key errors point here)
  SNode value;
};

// For messages: "'abc'" for a scalar, "a list", "a map", "null".
std::string describe(const SNode& node);
// A node as YAML flow text (a sweep variant's values, an example with a key taken out).
std::string flow(const SNode& node);

// Scene files are small and shallow (the shipped ones: under 2 KB, 6 levels); these
// limits stop hostile input (deep nesting, alias bombs) before it costs memory.
inline constexpr int kMaxTreeDepth = 64;
inline constexpr long kMaxTreeNodes = 100'000;  // values, aliases counted expanded

// Parses one YAML document. Syntax errors, duplicate keys, non-scalar keys, several
// documents and the limits above are appended to `diags`; on a syntax error or a
// limit the result is a null node. An empty text gives a null node at 1:1.
// `path_prefix` is prepended to the paths of duplicate-key errors (for overrides).
SNode parse_tree(const std::string& text, const std::string& file,
                 std::vector<Diagnostic>& diags, const std::string& path_prefix = "");

}  // namespace keyhole::scene
