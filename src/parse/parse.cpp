// Scene validation and `--set` overrides. The YAML text becomes a
// source-tracked tree (tree.hpp), overrides are spliced into that tree, and then one
// pass reads it into a Scene that starts from default_scene(). Every problem is
// collected, so a user fixes a scene in one round instead of one error per run.
#include <algorithm>
#include <unordered_map>
#include <charconv>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "parse/parse.hpp"
#include "parse/parse_reader.hpp"
#include "parse/tree.hpp"

namespace keyhole {
namespace {

using namespace scene_detail;

// ---- overrides ------------------------------------------------------------------

// Splices one `PATH=VALUE` into the tree. Missing map keys are created (then
// validated like any key); indexes must exist. Errors point at the override itself.
bool splice(SNode& root, const std::vector<std::string>& parts, SNode value, const SourceLoc& at,
            const std::string& path, std::vector<Diagnostic>& diags);

void apply_override(SNode& root, const std::string& ov, std::vector<Diagnostic>& diags) {
  // Long overrides are refused before anything copies them (each node made from one
  // carries its text as the file of its location).
  if (ov.size() > kMaxOverrideBytes) {
    const std::string head = escape(ov.substr(0, 40));
    diags.push_back({SourceLoc{"--set " + head + "...", 1, 1}, "",
                     "override longer than " + std::to_string(kMaxOverrideBytes) + " bytes"});
    return;
  }
  const std::string label = "--set " + ov;
  const SourceLoc at{label, 1, 1};
  const std::size_t eq = ov.find('=');
  if (eq == std::string::npos) {
    diags.push_back({at, "", "expected PATH=VALUE, got '" + clip(ov) + "' (no '=')"});
    return;
  }
  const std::string path = ov.substr(0, eq);
  if (path.empty()) {
    diags.push_back({at, "", "expected PATH=VALUE, got an empty PATH"});
    return;
  }
  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const std::size_t dot = path.find('.', start);
    parts.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const std::string& p : parts) {
    if (p.empty()) {
      diags.push_back({at, path, "empty key in the override path"});
      return;
    }
  }
  if (parts.size() > kMaxOverrideDepth) {
    diags.push_back({at, path.substr(0, 60) + "...", "override path deeper than " +
                                                          std::to_string(kMaxOverrideDepth) + " keys"});
    return;
  }

  std::vector<Diagnostic> value_diags;
  SNode value = scene::parse_tree(ov.substr(eq + 1), label, value_diags, path);
  if (!value_diags.empty()) {
    for (Diagnostic& d : value_diags) {
      if (d.path.empty()) d.path = path;
      diags.push_back(std::move(d));
    }
    return;
  }

  splice(root, parts, std::move(value), at, path, diags);
}

// Puts `value` at `parts` in the tree: missing map keys are created, list indexes must
// exist. Errors are located at `at`; false when the path does not fit the tree.
bool splice(SNode& root, const std::vector<std::string>& parts, SNode value, const SourceLoc& at,
            const std::string& path, std::vector<Diagnostic>& diags) {
  SNode* node = &root;
  std::string walked;
  for (const std::string& key : parts) {
    // An empty `key:` in the scene (or a node just created) can take new keys.
    if (node->is_null()) node->kind = SNode::Kind::map;
    if (node->is_map()) {
      SNode* next = node->find(key);
      if (!next) {
        SNode fresh;
        fresh.loc = at;
        node->entries.push_back(SEntry{key, at, std::move(fresh)});
        next = &node->entries.back().value;
      }
      node = next;
    } else if (node->is_sequence()) {
      std::size_t index = 0;
      const auto r = std::from_chars(key.data(), key.data() + key.size(), index);
      const std::string where = walked.empty() ? "the scene" : "'" + walked + "'";
      if (r.ec != std::errc() || r.ptr != key.data() + key.size()) {
        diags.push_back({at, path, where + " is a list: expected an index, got '" + clip(key) + "'"});
        return false;
      }
      if (index >= node->items.size()) {
        diags.push_back({at, path, "index " + clip(key) + " is out of range: " + where + " has " +
                                       items(node->items.size())});
        return false;
      }
      node = &node->items[index];
    } else {
      diags.push_back({at, path, "cannot set '" + clip(key) + "' inside '" + walked +
                                     "': it is a scalar (" + describe(*node) + ")"});
      return false;
    }
    walked = join(walked, key);
  }
  *node = std::move(value);
  return true;
}

// ---- sweeps ---------------------------------------------------------------------

// "<index>_<key>-<value>_..." from the last key of each path, in file-name characters
std::string variant_dir(std::size_t index, std::size_t count, const std::vector<std::pair<std::string, std::string>>& values) {
  std::string d = std::to_string(index);
  const std::size_t width = std::to_string(count > 0 ? count - 1 : 0).size();
  d.insert(0, width - std::min(width, d.size()), '0');
  std::string name;
  for (const auto& [path, value] : values) {
    const std::string key = path.substr(path.rfind('.') == std::string::npos ? 0 : path.rfind('.') + 1);
    std::string v;
    for (char c : value) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-';
      if (ok) v += c;
      else if (!v.empty() && v.back() != '_' && (c == ',' || c == ' ')) v += '_';
    }
    name += (name.empty() ? "" : "_") + key + "-" + v;
  }
  if (name.size() > 80) name.resize(80);
  return d + "_" + name;
}

// A tree as block YAML, the scalars in flow form (see flow).
void block(const SNode& n, int depth, std::string& out) {
  const std::string pad(static_cast<std::size_t>(2 * depth), ' ');
  if (n.is_map() && !n.entries.empty()) {
    for (const SEntry& e : n.entries) {
      out += pad + e.key + ":";
      if ((e.value.is_map() && !e.value.entries.empty()) || (e.value.is_sequence() && !e.value.items.empty())) {
        out += "\n";
        block(e.value, depth + 1, out);
      } else {
        out += " " + flow(e.value) + "\n";
      }
    }
  } else if (n.is_sequence() && !n.items.empty()) {
    for (const SNode& it : n.items) {
      if (it.is_map() || it.is_sequence()) out += pad + "- " + flow(it) + "\n";
      else out += pad + "- " + flow(it) + "\n";
    }
  } else {
    out += pad + flow(n) + "\n";
  }
}

// The base of a sweep as YAML: the tree with `name` explicit and the render meshes'
// paths absolute (they are relative to the scene file's folder).
std::string base_yaml(SNode root, const Scene& base, const std::string& file) {
  if (!root.find("name")) {
    SNode n;
    n.kind = SNode::Kind::scalar;
    n.text = base.name;
    n.plain = false;
    root.entries.insert(root.entries.begin(), SEntry{"name", root.loc, n});
  }
  const std::filesystem::path dir = std::filesystem::path(file).parent_path();
  const auto absolute = [&](SNode& p) {
    if (!p.is_scalar() || p.text.empty()) return;
    const std::filesystem::path f(p.text);
    p.text = std::filesystem::absolute(f.is_absolute() ? f : dir / f).lexically_normal().string();
    p.plain = false;
  };
  if (SNode* r = root.find("render"))
    if (SNode* m = r->find("meshes")) {
      if (SNode* l = m->find("links"))
        for (SNode& it : l->items) absolute(it);
      if (SNode* i = m->find("instrument")) absolute(*i);
      if (SNode* o = m->find("orifice")) absolute(*o);
    }
  std::string out;
  block(root, 0, out);
  return out;
}

struct SweepPoint {
  std::vector<std::string> path;  // dotted
  std::vector<const SNode*> value;
  std::vector<SourceLoc> at;      // where each value was written
};

// Reads `sweep:` into the variants' (path, value) lists; errors at the sweep's keys.
std::vector<SweepPoint> read_sweep(const SNode& n, SweepConfig& sw, std::vector<Diagnostic>& diags) {
  std::vector<SweepPoint> points;
  const auto err = [&](const SourceLoc& loc, const std::string& path, const std::string& msg) {
    diags.push_back({loc, path, msg});
  };
  if (!n.is_map()) {
    err(n.loc, "sweep", "expected a map with 'grid' and/or 'variants', got " + describe(n));
    return points;
  }
  for (const SEntry& e : n.entries)
    if (e.key != "grid" && e.key != "variants" && e.key != "metric")
      err(e.key_loc, "sweep." + e.key, "unknown key '" + e.key + "' (valid keys: grid, variants, metric)");
  const auto check_path = [&](const SEntry& e, const std::string& where) {
    if (e.key.empty() || e.key.front() == '.' || e.key.back() == '.' || e.key.find("..") != std::string::npos) {
      err(e.key_loc, where, "expected a scene path such as controller.broyden.alpha, got '" + e.key + "'");
      return false;
    }
    if (e.key == "sweep" || e.key.rfind("sweep.", 0) == 0) {
      err(e.key_loc, where, "a sweep cannot sweep its own keys");
      return false;
    }
    return true;
  };
  const SNode* grid = n.find("grid");
  const SNode* list = n.find("variants");
  if (!grid && !list) err(n.loc, "sweep", "expected 'grid' and/or 'variants'");
  if (const SNode* m = n.find("metric")) {
    bool ok = false;
    for (const char* k : kSweepMetrics) ok = ok || (m->is_scalar() && m->text == k);
    if (ok) sw.metric = m->text;
    else err(m->loc, "sweep.metric", "expected one of median_convergence_time, converged, median_final_error, rms_tracking_error, got " + describe(*m));
  }
  std::size_t count = 1;
  std::vector<const SEntry*> axes;
  if (grid) {
    if (!grid->is_map() || grid->entries.empty()) {
      err(grid->loc, "sweep.grid", "expected a map of scene paths to lists of values, got " + describe(*grid));
    } else {
      for (const SEntry& e : grid->entries) {
        const std::string where = "sweep.grid." + e.key;
        if (!check_path(e, where)) continue;
        if (!e.value.is_sequence() || e.value.items.empty()) {
          err(e.value.loc, where, "expected a non-empty list of values, got " + describe(e.value));
          continue;
        }
        count *= e.value.items.size();
        if (count > kMaxSweepVariants) {
          err(e.key_loc, where, "the grid has more than " + std::to_string(kMaxSweepVariants) + " variants");
          return {};
        }
        axes.push_back(&e);
        sw.paths.push_back(e.key);
      }
      if (axes.size() == grid->entries.size()) {
        for (std::size_t i = 0; i < count; ++i) {
          SweepPoint p;
          std::size_t rest = i;
          // the first key varies slowest
          std::vector<std::size_t> at(axes.size());
          for (std::size_t a = axes.size(); a-- > 0;) {
            at[a] = rest % axes[a]->value.items.size();
            rest /= axes[a]->value.items.size();
          }
          for (std::size_t a = 0; a < axes.size(); ++a) {
            const SNode& v = axes[a]->value.items[at[a]];
            p.path.push_back(axes[a]->key);
            p.value.push_back(&v);
            p.at.push_back(v.loc);
          }
          points.push_back(std::move(p));
        }
      }
    }
  }
  if (list) {
    if (!list->is_sequence() || list->items.empty()) {
      err(list->loc, "sweep.variants", "expected a non-empty list of maps (scene path: value), got " + describe(*list));
    } else if (points.size() + list->items.size() > kMaxSweepVariants) {
      err(list->loc, "sweep.variants", "the sweep has more than " + std::to_string(kMaxSweepVariants) + " variants");
    } else {
      for (std::size_t i = 0; i < list->items.size(); ++i) {
        const SNode& v = list->items[i];
        const std::string where = "sweep.variants." + std::to_string(i);
        if (!v.is_map() || v.entries.empty()) {
          err(v.loc, where, "expected a map of scene paths to values, got " + describe(v));
          continue;
        }
        SweepPoint p;
        bool ok = true;
        for (const SEntry& e : v.entries) {
          if (!check_path(e, where + "." + e.key)) {
            ok = false;
            continue;
          }
          p.path.push_back(e.key);
          p.value.push_back(&e.value);
          p.at.push_back(e.value.loc);
          if (std::find(sw.paths.begin(), sw.paths.end(), e.key) == sw.paths.end()) sw.paths.push_back(e.key);
        }
        if (ok) points.push_back(std::move(p));
      }
    }
  }
  return points;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& file,
                  const std::vector<std::string>& overrides, const MeshCheck* meshes) {
  std::vector<Diagnostic> diags;
  SNode root = scene::parse_tree(text, file, diags);
  // A syntax error leaves nothing to validate; more errors would only be noise.
  if (root.is_null() && !diags.empty()) throw SceneError(std::move(diags));

  for (const std::string& ov : overrides) apply_override(root, ov, diags);

  Scene s = default_scene();
  if (root.is_null()) {
    diags.push_back({root.loc, "", "the scene is empty: expected a map with at least 'time' and 'trials'"});
  } else if (!root.is_map()) {
    diags.push_back({root.loc, "", "the scene must be a map of keys, got " + describe(root)});
  } else {
    // sweep: the scene without it is the base; each variant is it with the variant's
    // values spliced in, read as a whole scene (errors at the sweep's own lines)
    std::optional<SNode> sweep;
    const auto it = std::find_if(root.entries.begin(), root.entries.end(), [](const SEntry& e) { return e.key == "sweep"; });
    if (it != root.entries.end()) {
      sweep = std::move(it->value);
      root.entries.erase(it);
    }
    Reader(diags, meshes).read(root, file, s);
    if (sweep) {
      s.sweep.enabled = true;
      s.sweep.base_yaml = base_yaml(root, s, file);
      const std::vector<SweepPoint> points = read_sweep(*sweep, s.sweep, diags);
      const std::size_t base_errors = diags.size();
      std::vector<std::string> reported;  // the variants' problems, each once
      for (std::size_t i = 0; i < points.size() && base_errors == 0; ++i) {
        const SweepPoint& p = points[i];
        SNode tree = root;
        std::vector<Diagnostic> vd;
        SweepVariant v;
        bool fits = true;
        for (std::size_t k = 0; k < p.path.size(); ++k) {
          std::vector<std::string> parts;
          for (std::size_t start = 0;;) {
            const std::size_t dot = p.path[k].find('.', start);
            parts.push_back(p.path[k].substr(start, dot == std::string::npos ? std::string::npos : dot - start));
            if (dot == std::string::npos) break;
            start = dot + 1;
          }
          fits &= splice(tree, parts, *p.value[k], p.at[k], p.path[k], vd);
          v.values.emplace_back(p.path[k], flow(*p.value[k]));
        }
        Scene vs = default_scene();
        if (fits) Reader(vd, meshes).read(tree, file, vs);
        // the same problem in many variants is reported once
        for (Diagnostic& d : vd) {
          const std::string key = d.str();
          const bool seen = std::find(reported.begin(), reported.end(), key) != reported.end();
          if (!seen) {
            reported.push_back(key);
            std::string which;
            for (const auto& [path, value] : v.values) which += (which.empty() ? "" : ", ") + path + " = " + value;
            d.message += " (in sweep variant " + std::to_string(i) + ": " + which + ")";
            diags.push_back(std::move(d));
          }
        }
        v.dir = variant_dir(i, points.size(), v.values);
        v.scene = std::make_shared<const Scene>(std::move(vs));
        s.sweep.variants.push_back(std::move(v));
      }
    }
  }
  if (diags.empty()) return s;

  // File order for the scene's own errors; override errors after, in --set order.
  // (ranked once each, through a map: 20 000 overrides with an error each stay linear)
  std::unordered_map<std::string, std::size_t> order;
  for (std::size_t i = overrides.size(); i-- > 0;) order["--set " + overrides[i]] = i + 1;  // the first wins
  std::vector<std::pair<std::size_t, std::size_t>> keys(diags.size());  // rank, index
  for (std::size_t i = 0; i < diags.size(); ++i) {
    const std::string& f = diags[i].loc.file;
    const auto it = f == file ? order.end() : order.find(f);
    keys[i] = {f == file ? 0 : it != order.end() ? it->second : overrides.size() + 1, i};
  }
  std::stable_sort(keys.begin(), keys.end(), [&](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    const SourceLoc &la = diags[a.second].loc, &lb = diags[b.second].loc;
    if (la.line != lb.line) return la.line < lb.line;
    return la.col < lb.col;
  });
  std::vector<Diagnostic> sorted;
  sorted.reserve(diags.size());
  for (const auto& k : keys) sorted.push_back(std::move(diags[k.second]));
  diags = std::move(sorted);
  throw SceneError(std::move(diags));
}

}  // namespace keyhole
