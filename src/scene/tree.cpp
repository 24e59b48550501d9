#include "scene/tree.hpp"

#include <yaml-cpp/yaml.h>

namespace keyhole::scene {

const SNode* SNode::find(std::string_view key) const {
  for (const SEntry& e : entries)
    if (e.key == key) return &e.value;
  return nullptr;
}

SNode* SNode::find(std::string_view key) {
  for (SEntry& e : entries)
    if (e.key == key) return &e.value;
  return nullptr;
}

std::string describe(const SNode& node) {
  switch (node.kind) {
    case SNode::Kind::scalar: return "'" + node.text + "'";
    case SNode::Kind::sequence: return "a list";
    case SNode::Kind::map: return "a map";
    case SNode::Kind::null: break;
  }
  return "null";
}

namespace {

// Scene files are shallow; these limits only stop hostile input: a recursive alias
// (`&a [*a]`, which yaml-cpp turns into a cycle) or an alias bomb would otherwise
// recurse forever or expand exponentially.
constexpr int kMaxDepth = 128;
constexpr long kMaxNodes = 1'000'000;

struct Builder {
  std::string file;
  std::vector<Diagnostic>& diags;
  long nodes = 0;
  bool aborted = false;  // limit hit: one error, then stop copying

  SourceLoc loc_of(const YAML::Mark& m, const SourceLoc& fallback) const {
    if (m.line < 0 || m.column < 0) return fallback;
    return SourceLoc{file, m.line + 1, m.column + 1};
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  SNode convert(const YAML::Node& n, const std::string& path, const SourceLoc& fallback,
                int depth) {
    SNode out;
    out.loc = loc_of(n.Mark(), fallback);
    if (aborted) return out;
    if (depth > kMaxDepth || ++nodes > kMaxNodes) {
      aborted = true;
      // A cycle makes the path as long as the limit: keep its readable start.
      const std::string shown = path.size() > 60 ? path.substr(0, 60) + "..." : path;
      diags.push_back({out.loc, shown,
                       depth > kMaxDepth ? "nesting too deep (a recursive alias?)"
                                         : "document too large (an alias bomb?)"});
      return out;
    }
    switch (n.Type()) {
      case YAML::NodeType::Scalar:
        out.kind = SNode::Kind::scalar;
        out.text = n.Scalar();
        break;
      case YAML::NodeType::Sequence: {
        out.kind = SNode::Kind::sequence;
        std::size_t i = 0;
        for (const YAML::Node& item : n) {
          out.items.push_back(convert(item, join(path, std::to_string(i)), out.loc, depth + 1));
          ++i;
        }
        break;
      }
      case YAML::NodeType::Map:
        out.kind = SNode::Kind::map;
        // Range-for keeps the iterator's pair alive (it->first would dangle).
        for (const auto& kv : n) {
          const YAML::Node& k = kv.first;
          const SourceLoc key_loc = loc_of(k.Mark(), out.loc);
          if (!k.IsScalar()) {
            diags.push_back({key_loc, path,
                             "map keys must be plain scalars, got " +
                                 std::string(k.IsMap() ? "a map" : k.IsSequence() ? "a list" : "null")});
            continue;
          }
          const std::string key = k.Scalar();
          const std::string sub = join(path, key);
          if (const SEntry* first = find_entry(out, key)) {
            diags.push_back({key_loc, sub,
                             "duplicate key '" + key + "' (first at line " +
                                 std::to_string(first->key_loc.line) + ")"});
            continue;  // keep the first, so validation still sees one value
          }
          SNode value = convert(kv.second, sub, key_loc, depth + 1);
          // yaml-cpp marks an empty value (`key:` then a newline) at the next token,
          // often lines below; point at the key instead, which is what the user wrote.
          if (value.is_null() && value.loc.line != key_loc.line) value.loc = key_loc;
          out.entries.push_back(SEntry{key, key_loc, std::move(value)});
        }
        break;
      case YAML::NodeType::Null:
      case YAML::NodeType::Undefined:
        break;
    }
    return out;
  }

  static const SEntry* find_entry(const SNode& map, const std::string& key) {
    for (const SEntry& e : map.entries)
      if (e.key == key) return &e;
    return nullptr;
  }
};

}  // namespace

SNode parse_tree(const std::string& text, const std::string& file,
                 std::vector<Diagnostic>& diags, const std::string& path_prefix) {
  const SourceLoc start{file, 1, 1};
  std::vector<YAML::Node> docs;
  try {
    docs = YAML::LoadAll(text);
  } catch (const YAML::Exception& e) {
    // ParserException (and DeepRecursion) carry the position of the problem.
    SNode bad;
    bad.loc = start;
    const SourceLoc at = e.mark.line >= 0 ? SourceLoc{file, e.mark.line + 1, e.mark.column + 1}
                                          : start;
    diags.push_back({at, "", e.msg});
    return bad;
  }
  Builder b{file, diags};
  if (docs.empty()) {
    SNode empty;
    empty.loc = start;
    return empty;
  }
  if (docs.size() > 1) {
    diags.push_back({b.loc_of(docs[1].Mark(), start), "",
                     "expected one YAML document, got " + std::to_string(docs.size())});
  }
  return b.convert(docs[0], path_prefix, start, 0);
}

}  // namespace keyhole::scene
