#include "parse/tree.hpp"

#include <sstream>
#include <unordered_map>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/exceptions.h>
#include <yaml-cpp/mark.h>
#include <yaml-cpp/parser.h>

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

std::string flow(const SNode& n) {
  switch (n.kind) {
    case SNode::Kind::null: return "null";
    case SNode::Kind::scalar: {
      if (n.plain) return n.text;
      std::string q = "\"";
      for (char c : n.text) {
        if (c == '"' || c == '\\') q += '\\';
        q += c;
      }
      return q + "\"";
    }
    case SNode::Kind::sequence: {
      std::string t = "[";
      for (std::size_t i = 0; i < n.items.size(); ++i) t += (i ? ", " : "") + flow(n.items[i]);
      return t + "]";
    }
    case SNode::Kind::map: {
      std::string t = "{";
      for (std::size_t i = 0; i < n.entries.size(); ++i)
        t += (i ? ", " : "") + n.entries[i].key + ": " + flow(n.entries[i].value);
      return t + "}";
    }
  }
  return "";
}

std::string describe(const SNode& node) {
  switch (node.kind) {
    case SNode::Kind::scalar: return "'" + clip(node.text) + "'";
    case SNode::Kind::sequence: return "a list";
    case SNode::Kind::map: return "a map";
    case SNode::Kind::null: break;
  }
  return "null";
}

namespace {

// A limit was hit: the one error to report, then parsing stops.
struct LimitHit {
  Diagnostic diag;
};

// Builds the tree straight from the parser's events. yaml-cpp's own Node API is not
// used: its LoadAll loops forever on some one-byte inputs (`,`) in the version
// Debian 12 ships, and an alias there is a shared node we could not count.
class Builder : public YAML::EventHandler {
 public:
  Builder(const std::string& file, std::vector<Diagnostic>& diags, const std::string& prefix)
      : file_(file), diags_(diags), prefix_(prefix) {}

  bool done() const { return have_root_; }
  SNode take_root() { return std::move(root_); }
  SourceLoc doc_start() const { return doc_start_; }

  SourceLoc loc_of(const YAML::Mark& m) const {
    if (m.line < 0 || m.column < 0) return SourceLoc{file_, 1, 1};
    return SourceLoc{file_, m.line + 1, m.column + 1};
  }

  void OnDocumentStart(const YAML::Mark& mark) override { doc_start_ = loc_of(mark); }
  void OnDocumentEnd() override {}

  void OnNull(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    SNode n;
    n.loc = loc_of(mark);
    add(std::move(n), anchor, 1);
  }

  void OnAlias(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    const auto it = anchors_.find(anchor);
    if (it == anchors_.end())  // its node is still open: `&a [*a]`
      throw LimitHit{{loc_of(mark), path(), "an alias inside the node it names (a recursive alias)"}};
    count(it->second.nodes, mark);
    add(SNode(it->second.node), 0, it->second.nodes);
  }

  void OnScalar(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t anchor,
                const std::string& value) override {
    SNode n;
    n.kind = SNode::Kind::scalar;
    n.loc = loc_of(mark);
    n.text = value;
    // "?" is a plain scalar; "!" a quoted one; anything else an explicit tag
    n.plain = tag == "?" || tag == "tag:yaml.org,2002:int" || tag == "tag:yaml.org,2002:float";
    count(1, mark);
    add(std::move(n), anchor, 1);
  }

  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value) override {
    open(SNode::Kind::sequence, mark, anchor);
  }
  void OnSequenceEnd() override { close(); }

  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value) override {
    open(SNode::Kind::map, mark, anchor);
  }
  void OnMapEnd() override { close(); }

 private:
  struct Frame {
    SNode node;
    YAML::anchor_t anchor = 0;
    long first_node = 0;   // nodes_ when it opened: its size when it closes
    bool have_key = false;  // map: a key is waiting for its value
    SNode key;
    std::vector<bool> merged;  // map: entry i came from a merge key (a written key replaces it)
    bool have_merge = false;
    // map: key -> its entry, so that a map of tens of thousands of keys (hostile
    // input) is checked for duplicates in linear time
    std::unordered_map<std::string, std::size_t> index;
  };
  struct Anchored {
    SNode node;
    long nodes = 0;
  };

  void count(long n, const YAML::Mark& mark) {
    nodes_ += n;
    if (nodes_ > kMaxTreeNodes)
      throw LimitHit{{loc_of(mark), path(),
                      "more than " + std::to_string(kMaxTreeNodes) +
                          " values in the document (an alias bomb?)"}};
  }

  void open(SNode::Kind kind, const YAML::Mark& mark, YAML::anchor_t anchor) {
    if (static_cast<int>(stack_.size()) >= kMaxTreeDepth)
      throw LimitHit{{loc_of(mark), path(),
                      "nesting deeper than " + std::to_string(kMaxTreeDepth) + " levels"}};
    count(1, mark);
    Frame f;
    f.node.kind = kind;
    f.node.loc = loc_of(mark);
    f.anchor = anchor;
    f.first_node = nodes_ - 1;
    stack_.push_back(std::move(f));
  }

  void close() {
    Frame f = std::move(stack_.back());
    stack_.pop_back();
    add(std::move(f.node), f.anchor, nodes_ - f.first_node);
  }

  // The dotted path of the node being built, for messages.
  std::string path() const {
    std::string p = prefix_;
    for (const Frame& f : stack_) {
      std::string seg;
      if (f.node.is_sequence()) seg = std::to_string(f.node.items.size());
      else if (f.have_key) seg = f.key.is_scalar() ? f.key.text : "?";
      else continue;
      p = p.empty() ? seg : p + "." + seg;
    }
    // a long path is noise past its readable start
    return p.size() > 200 ? p.substr(0, 200) + "..." : p;
  }

  void add(SNode&& n, YAML::anchor_t anchor, long size) {
    if (anchor != 0) anchors_[anchor] = Anchored{n, size};
    if (stack_.empty()) {
      root_ = std::move(n);
      have_root_ = true;
      return;
    }
    Frame& top = stack_.back();
    if (top.node.is_sequence()) {
      top.node.items.push_back(std::move(n));
      return;
    }
    if (!top.have_key) {
      top.key = std::move(n);
      top.have_key = true;
      return;
    }
    const std::string sub = path();
    top.have_key = false;
    SNode key = std::move(top.key);
    if (!key.is_scalar()) {
      diags_.push_back({key.loc, prefix_path(sub),
                        "map keys must be plain scalars, got " +
                            std::string(key.is_map() ? "a map" : key.is_sequence() ? "a list" : "null")});
      return;
    }
    // yaml-cpp 0.7 reads `<<` as an ordinary key: merge keys are expanded here (a
    // quoted '<<' stays an ordinary key)
    if (key.plain && key.text == "<<") {
      if (top.have_merge) {
        diags_.push_back({key.loc, sub, "a second merge key '<<' in this map: merge several maps with `<<: [*a, *b]`"});
        return;
      }
      top.have_merge = true;
      merge(top, n, sub);
      return;
    }
    // yaml-cpp marks an empty value (`key:` then a newline) at the next token, often
    // lines below; point at the key instead, which is what the user wrote.
    if (n.is_null() && n.loc.line != key.loc.line) n.loc = key.loc;
    if (const auto it = top.index.find(key.text); it != top.index.end()) {
      const std::size_t i = it->second;
      SEntry& e = top.node.entries[i];
      if (top.merged[i]) {  // a key written beside `<<` wins over the merged one
        e = SEntry{std::move(key.text), key.loc, std::move(n)};
        top.merged[i] = false;
        return;
      }
      diags_.push_back({key.loc, sub,
                        "duplicate key '" + clip(key.text) + "' (first at line " +
                            std::to_string(e.key_loc.line) + ")"});
      return;  // keep the first, so validation still sees one value
    }
    top.index.emplace(key.text, top.node.entries.size());
    top.node.entries.push_back(SEntry{std::move(key.text), key.loc, std::move(n)});
    top.merged.push_back(false);
  }

  // `<<: *a` or `<<: [*a, *b]`: the keys of each map not in this one yet (written keys
  // and earlier maps win). The merged values keep their own locations, so an error in
  // one points at the text it was written in.
  void merge(Frame& top, const SNode& value, const std::string& sub) {
    const auto one = [&](const SNode& m) {
      if (!m.is_map()) {
        diags_.push_back({m.loc, sub, "a merge key '<<' takes a map or a list of maps (`<<: *name`), got " +
                                          describe(m)});
        return;
      }
      for (const SEntry& e : m.entries) {
        if (!top.index.emplace(e.key, top.node.entries.size()).second) continue;
        top.node.entries.push_back(e);
        top.merged.push_back(true);
      }
    };
    if (value.is_sequence()) {
      for (const SNode& m : value.items) one(m);
    } else {
      one(value);
    }
  }

  // a non-scalar key has no name of its own: the path of its map
  std::string prefix_path(const std::string& sub) const {
    const std::size_t dot = sub.rfind('.');
    return dot == std::string::npos ? prefix_ : sub.substr(0, dot);
  }

  const std::string& file_;
  std::vector<Diagnostic>& diags_;
  const std::string& prefix_;
  std::vector<Frame> stack_;
  std::unordered_map<YAML::anchor_t, Anchored> anchors_;
  long nodes_ = 0;
  SNode root_;
  bool have_root_ = false;
  SourceLoc doc_start_;
};

}  // namespace

SNode parse_tree(const std::string& text, const std::string& file,
                 std::vector<Diagnostic>& diags, const std::string& path_prefix) {
  const SourceLoc start{file, 1, 1};
  SNode bad;
  bad.loc = start;
  std::istringstream in(text);
  YAML::Parser parser(in);
  Builder b(file, diags, path_prefix);
  const std::size_t before = diags.size();
  try {
    if (!parser.HandleNextDocument(b)) {
      SNode empty;
      empty.loc = start;
      return empty;
    }
    // Only the second document's start is needed to refuse it; a parser that makes no
    // progress (yaml-cpp 0.7 on a stray `,`) would give documents forever.
    Builder second(file, diags, path_prefix);
    if (parser.HandleNextDocument(second)) {
      const SourceLoc at = second.doc_start();
      const SNode root = b.take_root();
      if (at.line == root.loc.line && at.col == root.loc.col && root.is_null())
        diags.push_back({at, path_prefix, "not valid YAML here"});
      else
        diags.push_back({at, path_prefix, "expected one YAML document, found another here"});
      return bad;
    }
  } catch (const LimitHit& hit) {
    diags.resize(before);  // what was found before the limit is noise beside it
    diags.push_back(hit.diag);
    return bad;
  } catch (const YAML::Exception& e) {
    // ParserException carries the position of the problem.
    const SourceLoc at = e.mark.line >= 0 ? SourceLoc{file, e.mark.line + 1, e.mark.column + 1}
                                          : start;
    diags.resize(before);
    diags.push_back({at, path_prefix, e.msg});
    return bad;
  }
  if (!b.done()) return bad;
  return b.take_root();
}

}  // namespace keyhole::scene
