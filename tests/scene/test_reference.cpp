// docs/scene-reference.md against the parser: every example in it parses, every key
// the parser accepts has a row (and every row is a key the parser accepts), every
// default written as code is the value the parser uses when the key is left out, and
// the resolved scene (`keyhole validate --print`) reads back to the same scene.
//
// The keys the parser accepts are found by asking it: a map given the unknown key
// `zzz_probe` is refused with the list of its valid keys, so no list of keys is kept
// here. Adding a key to the parser without a row in the reference fails the test with
// the key's name.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/scene_file.hpp"
#include "parse/parse.hpp"
#include "sensor/sensor.hpp"
#include "target/target.hpp"
#include "scene/scene.hpp"
#include "parse/tree.hpp"

namespace keyhole {
namespace {

namespace fs = std::filesystem;
using scene::SNode;

const std::string kDoc = std::string(KEYHOLE_SOURCE_DIR) + "/docs/scene-reference.md";

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Row {
  std::string key;      // `trials[].mode`
  std::string type;
  std::string dflt;     // the default cell as written
  int line = 0;
};

struct Example {
  std::string yaml;
  int line = 0;  // of the opening fence
};

struct Reference {
  std::vector<Row> rows;
  std::vector<Example> examples;
  const Row* find(const std::string& key) const {
    for (const Row& r : rows)
      if (r.key == key) return &r;
    return nullptr;
  }
};

// Cells split on `|` not escaped as `\|`.
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (std::size_t i = 1; i < line.size(); ++i) {
    if (line[i] == '|' && line[i - 1] != '\\') {
      const auto b = cur.find_first_not_of(' ');
      const auto e = cur.find_last_not_of(' ');
      out.push_back(b == std::string::npos ? "" : cur.substr(b, e - b + 1));
      cur.clear();
    } else {
      cur += line[i];
    }
  }
  return out;
}

Reference load_reference() {
  Reference ref;
  std::istringstream in(read(kDoc));
  std::string line;
  int n = 0;
  bool in_yaml = false;
  Example ex;
  while (std::getline(in, line)) {
    ++n;
    if (in_yaml) {
      if (line == "```") {
        ref.examples.push_back(ex);
        in_yaml = false;
      } else {
        ex.yaml += line + "\n";
      }
      continue;
    }
    if (line == "```yaml") {
      in_yaml = true;
      ex = Example{"", n};
      continue;
    }
    if (line.rfind("| `", 0) != 0) continue;
    const std::vector<std::string> c = cells(line);
    if (c.size() != 6) {
      ADD_FAILURE() << kDoc << ":" << n << ": a key row needs 6 cells (key, type, unit, range, default, meaning), has "
                    << c.size();
      continue;
    }
    Row r{c[0].substr(1, c[0].size() - 2), c[1], c[4], n};
    ref.rows.push_back(r);
  }
  return ref;
}

// `trials[].mode` -> trials.0.mode (the first item stands for every item)
std::string dotted(const std::string& key) {
  std::string s = key;
  for (std::size_t at; (at = s.find("[]")) != std::string::npos;) s.replace(at, 2, ".0");
  return s;
}

std::vector<std::string> split_path(const std::string& p) {
  std::vector<std::string> parts;
  std::stringstream ss(p);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return parts;
}

// The node at `parts` (list indexes as numbers), or nullptr.
SNode* at(SNode& root, const std::vector<std::string>& parts) {
  SNode* n = &root;
  for (const std::string& p : parts) {
    if (n->is_map()) {
      n = n->find(p);
    } else if (n->is_sequence()) {
      const std::size_t i = static_cast<std::size_t>(std::stoul(p));
      n = i < n->items.size() ? &n->items[i] : nullptr;
    } else {
      return nullptr;
    }
    if (!n) return nullptr;
  }
  return n;
}

SNode tree_of(const std::string& yaml) {
  std::vector<Diagnostic> diags;
  SNode root = scene::parse_tree(yaml, kDoc, diags);
  EXPECT_TRUE(diags.empty()) << format_diagnostics(diags);
  return root;
}

// The resolved scene, or "" when the parser refuses it (its errors in `why`).
std::string resolved(const std::string& yaml, const std::vector<std::string>& sets, std::string* why = nullptr) {
  try {
    const Scene s = parse_scene(yaml, kDoc, sets);
    if (!s.sweep.enabled) return resolved_yaml_render(s);
    // a sweep's resolved text keeps its base as written: compare its variants' scenes
    std::string all = "metric: " + s.sweep.metric + "\n";
    for (const SweepVariant& v : s.sweep.variants) all += v.dir + ":\n" + resolved_yaml_render(*v.scene);
    return all;
  } catch (const SceneError& e) {
    if (why) *why = format_diagnostics(e.diagnostics());
    return "";
  }
}

// What the parser says of `sets` on an example: its diagnostics, or none.
std::vector<Diagnostic> diagnostics(const std::string& yaml, const std::vector<std::string>& sets) {
  try {
    (void)parse_scene(yaml, kDoc, sets);
  } catch (const SceneError& e) {
    return e.diagnostics();
  }
  return {};
}

// The valid keys the parser lists for the map at `path` (dotted, "" = the root), over
// every example (some maps are read only with some orifice or controller types).
std::set<std::string> valid_keys(const Reference& ref, const std::string& path, bool list_of_maps) {
  std::set<std::string> keys;
  const std::string target = list_of_maps ? path + ".0" : path;
  std::vector<std::string> probes;
  if (path.empty()) {
    probes = {"zzz_probe=1"};
  } else if (list_of_maps) {
    probes = {target + "={zzz_probe: 1}", path + "=[{zzz_probe: 1}]"};
  } else {
    probes = {target + "={zzz_probe: 1}"};
  }
  const std::string where = target.empty() ? "zzz_probe" : target + ".zzz_probe";
  static const std::regex hint(R"(\(valid keys: ([^)]*)\)$)");
  for (const Example& ex : ref.examples)
    for (const std::string& p : probes)
      for (const Diagnostic& d : diagnostics(ex.yaml, {p})) {
        std::smatch m;
        if (d.path != where || !std::regex_search(d.message, m, hint)) continue;
        std::stringstream ss(m[1].str());
        std::string k;
        while (std::getline(ss, k, ',')) keys.insert(k.substr(k.find_first_not_of(' ')));
      }
  return keys;
}

// `map (as `controller`)` -> "controller"
std::string alias_of(const Row& r) {
  static const std::regex as(R"(^map \(as `([^`]+)`\)$)");
  std::smatch m;
  return std::regex_match(r.type, m, as) ? m[1].str() : "";
}

bool is_map(const Row& r) { return r.type == "map" || r.type == "number or map" || !alias_of(r).empty(); }

TEST(SceneReference, EveryExampleParses) {
  const Reference ref = load_reference();
  ASSERT_GE(ref.examples.size(), 4u);
  ASSERT_GE(ref.rows.size(), 100u);
  for (const Example& ex : ref.examples) {
    std::string why;
    EXPECT_FALSE(resolved(ex.yaml, {}, &why).empty()) << kDoc << ":" << ex.line << ": the example does not parse:\n"
                                                      << why;
  }
}

TEST(SceneReference, EveryKeyTheParserAcceptsHasARowAndEveryRowIsAKey) {
  const Reference ref = load_reference();
  std::set<std::string> seen;
  for (const Row& r : ref.rows) {
    EXPECT_TRUE(seen.insert(r.key).second) << kDoc << ":" << r.line << ": key '" << r.key << "' has two rows";
  }
  // maps to ask: the root, then every row typed as a map or a list of maps
  struct Ask {
    std::string key;  // as in the reference ("" = root)
    bool list = false;
  };
  std::vector<Ask> asks{{"", false}};
  for (const Row& r : ref.rows) {
    if (is_map(r)) asks.push_back({r.key, false});
    if (r.type == "list of maps") asks.push_back({r.key, true});
  }
  std::set<std::string> accepted;  // every key the parser listed, reference notation
  for (const Ask& a : asks) {
    const Row* row = a.key.empty() ? nullptr : ref.find(a.key);
    const std::string alias = row ? alias_of(*row) : "";
    const std::set<std::string> keys = valid_keys(ref, dotted(a.key), a.list);
    EXPECT_FALSE(keys.empty()) << "the parser listed no keys for '" << a.key
                               << "' in any example: give an example that has it (" << kDoc << ")";
    const std::string parent = a.key.empty() ? "" : a.key + (a.list ? "[]." : ".");
    for (const std::string& k : keys) {
      accepted.insert(parent + k);
      // a map "as X" has X's keys
      const std::string documented = alias.empty() ? parent + k : alias + "." + k;
      EXPECT_TRUE(ref.find(documented))
          << "the parser accepts '" << parent + k << "' but " << kDoc << " has no row for '" << documented
          << "': add `| `" << documented << "` | type | unit | range | default | meaning |` to its section";
    }
  }
  for (const Row& r : ref.rows)
    EXPECT_TRUE(accepted.count(r.key))
        << kDoc << ":" << r.line << ": '" << r.key << "' is not a key the parser accepts (a stale row?)";
}

// A default cell: "`v`" (one value), "foam `v`; rectal `w`" (by orifice.type), or words.
std::map<std::string, std::string> defaults_of(const Row& r) {
  std::map<std::string, std::string> out;  // orifice type ("" = any) -> YAML
  static const std::regex one(R"(^`([^`]*)`)");
  static const std::regex per(R"((jacobian|fulcrum|foam|rectal) `([^`]*)`)");
  std::smatch m;
  if (std::regex_search(r.dflt, m, one)) {
    out[""] = m[1].str();
    return out;
  }
  std::string rest;
  for (auto it = std::sregex_iterator(r.dflt.begin(), r.dflt.end(), per); it != std::sregex_iterator(); ++it) {
    out[(*it)[1].str()] = (*it)[2].str();
    rest += (rest.empty() ? "" : "; ") + it->str();
  }
  if (rest != r.dflt) out.clear();  // words around them: not a checkable default
  return out;
}

// Each code default, in each example that writes the key's map: the example with the
// key left out and the example with the key set to the default are the same scene.
TEST(SceneReference, DefaultsAreTheParsersDefaults) {
  const Reference ref = load_reference();
  int checked = 0;
  for (const Row& r : ref.rows) {
    const std::map<std::string, std::string> d = defaults_of(r);
    if (d.empty()) continue;
    std::set<std::string> checked_for;
    const std::vector<std::string> parts = split_path(dotted(r.key));
    const std::vector<std::string> parent(parts.begin(), parts.end() - 1);
    for (const Example& ex : ref.examples) {
      SNode root = tree_of(ex.yaml);
      const SNode* type = at(root, {"orifice", "type"});
      const std::string otype = type ? type->text : "jacobian";
      const auto it = d.count("") ? d.find("") : d.find(otype);
      if (it == d.end()) continue;
      SNode* map = at(root, parent);
      if (!map || !map->is_map()) continue;  // the default holds in a map that is written
      auto& entries = map->entries;
      entries.erase(std::remove_if(entries.begin(), entries.end(),
                                   [&](const scene::SEntry& e) { return e.key == parts.back(); }),
                    entries.end());
      const std::string without = scene::flow(root);
      const std::string a = resolved(without, {});
      const std::string b = resolved(without, {dotted(r.key) + "=" + it->second});
      if (a.empty() || b.empty()) continue;  // the key cannot be left out or set here
      EXPECT_EQ(a, b) << kDoc << ":" << r.line << ": the default of '" << r.key << "' is not `" << it->second
                      << "` (example at line " << ex.line << ")";
      checked_for.insert(it->first);
      ++checked;
    }
    for (const auto& [t, v] : d)
      EXPECT_TRUE(checked_for.count(t))
          << kDoc << ":" << r.line << ": the default `" << v << "` of '" << r.key << "'"
          << (t.empty() ? "" : " (" + t + ")")
          << " is checked in no example: write the key's map in an example where the key may be left out";
  }
  EXPECT_GE(checked, 100);
}

// `keyhole validate --print` writes resolved_yaml_render: it reads back to the same
// scene, for every shipped scene and every example of the reference.
TEST(SceneReference, EstimatorRowsAreTheKindsTables) {
  // the estimators' rows are generated from their kinds' tables (control/<kind>.cpp):
  // the page must hold each exactly, and no other controller.estimator.* row
  const std::vector<std::string> rows = estimator_reference_rows();
  ASSERT_GE(rows.size(), 6u);  // the type, lambda, p0, sigma0, Q, R
  std::vector<std::string> page;
  std::istringstream in(read(kDoc));
  for (std::string line; std::getline(in, line);)
    if (line.rfind("| `controller.estimator.", 0) == 0) page.push_back(line);
  for (const std::string& r : rows)
    EXPECT_NE(std::find(page.begin(), page.end(), r), page.end()) << "docs/scene-reference.md lacks the row\n" << r;
  for (const std::string& l : page)
    EXPECT_NE(std::find(rows.begin(), rows.end(), l), rows.end()) << "a row no estimator kind makes:\n" << l;
}

// the page's rows under `prefix`, which must be `rows` (the kinds' tables), in order
void expect_rows(const std::string& prefix, const std::vector<std::string>& rows) {
  std::vector<std::string> page;
  std::istringstream in(read(kDoc));
  for (std::string line; std::getline(in, line);)
    if (line.rfind("| `" + prefix, 0) == 0) page.push_back(line);
  std::string all;
  for (const std::string& r : rows) all += r + "\n";
  EXPECT_EQ(page, rows) << "docs/scene-reference.md's " << prefix << "* rows are not the kinds' tables; they are:\n"
                        << all;
}

TEST(SceneReference, OrificeRowsAreTheKindsTables) {
  // the orifice's rows (its type, point, axis, and each kind's keys) are generated from
  // the kinds' tables (orifice/<kind>.cpp): the page holds each, in that order, and no
  // other orifice.* row
  const std::vector<std::string> rows = orifice_reference_rows();
  ASSERT_GE(rows.size(), 30u);
  expect_rows("orifice.", rows);
}

TEST(SceneReference, TargetRowsAreTheKindsTables) {
  // the target's rows (its type, each kind's keys once, feed_forward), from
  // target/<kind>.cpp
  const std::vector<std::string> rows = target_reference_rows();
  ASSERT_GE(rows.size(), 10u);
  expect_rows("target.", rows);
}

TEST(SceneReference, SensorRowsAreTheKindsTables) {
  // the sensors' rows (each role, its type, the keys of the kinds that can fill it,
  // a map's fields), from sensor/<kind>.cpp
  const std::vector<std::string> rows = sensor_reference_rows();
  ASSERT_GE(rows.size(), 15u);
  expect_rows("sensors.", rows);
}

TEST(SceneReference, ResolvedSceneReadsBackToTheSameScene) {
  std::vector<std::pair<std::string, std::string>> scenes;  // file, text
  for (const char* dir : {"scenes/paper", "scenes/orifices", "scenes/tracking", "scenes/examples"})
    for (const auto& e : fs::directory_iterator(std::string(KEYHOLE_SOURCE_DIR) + "/" + dir))
      scenes.emplace_back(e.path().string(), read(e.path().string()));
  for (const Example& ex : load_reference().examples) scenes.emplace_back(kDoc, ex.yaml);
  ASSERT_GE(scenes.size(), 14u);
  for (const auto& [file, text] : scenes) {
    SCOPED_TRACE(file);
    const Scene s = parse_scene(text, file);
    const std::string y = resolved_yaml_render(s);
    const Scene back = parse_scene(y, file);
    EXPECT_EQ(resolved_yaml_render(back), y);
    ASSERT_EQ(back.trials.size(), s.trials.size());
    for (std::size_t i = 0; i < s.trials.size(); ++i) {
      const TrialConfig& t = s.trials[i];
      const TrialConfig& u = back.trials[i];
      EXPECT_EQ(u.name, t.name);
      EXPECT_EQ(u.controller.estimator.type, t.controller.estimator.type);
      EXPECT_EQ(u.target.type, t.target.type);
      EXPECT_EQ(target::values_of(u.target).v, target::values_of(t.target).v);
      EXPECT_EQ(u.target.feed_forward, t.target.feed_forward);
      EXPECT_EQ(u.target.lists, t.target.lists);
    }
    EXPECT_EQ(back.sensors.tip.enabled, s.sensors.tip.enabled);
    for (sensor::Role r : sensor::kRoles) {
      const SensorConfig &u = sensor::of(back.sensors, r), &t = sensor::of(s.sensors, r);
      EXPECT_EQ(u.enabled, t.enabled);
      EXPECT_EQ(u.type, t.type);
      if (t.enabled) EXPECT_EQ(sensor::values_of(u).v, sensor::values_of(t).v);
    }
  }
}

}  // namespace
}  // namespace keyhole
