// The scene reader: plots, render (cameras, meshes, lights, videos) and the geometry warnings.
#include "parse/parse_reader.hpp"

#include "orifice/orifice.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <tuple>

#include <Eigen/Geometry>

namespace keyhole::scene_detail {

void Reader::plots(const SNode& n, PlotsConfig& p) {
  const std::string path = "plots";
  if (!open_map(n, path, {"formats"})) return;
  const SNode* f = require(n, path, "formats");
  if (!f) return;
  const std::string fp = join(path, "formats");
  if (!f->is_sequence() || f->items.empty()) {
    error(f->loc, fp, "expected a non-empty list of formats (png, pdf, svg), got " + describe(*f));
    return;
  }
  std::vector<std::string> out;
  for (std::size_t i = 0; i < f->items.size(); ++i) {
    const SNode& it = f->items[i];
    const bool known = it.is_scalar() && std::any_of(kPlotFormats.begin(), kPlotFormats.end(),
                                                     [&](const char* k) { return it.text == k; });
    if (!known) {
      error(it.loc, join(fp, i), "expected png, pdf or svg, got " + describe(it));
    } else if (std::find(out.begin(), out.end(), it.text) != out.end()) {
      error(it.loc, join(fp, i), "'" + clip(it.text) + "' is already in the list");
    } else {
      out.push_back(it.text);
    }
  }
  if (out.size() == f->items.size()) p.formats = out;
}

bool Reader::pixels(const SNode& n, const std::string& path, int& out) {
  double v = 0;
  if (!number(n, path, closed(16, 4096), v)) return false;
  if (v != std::floor(v)) {
    error(n.loc, path, "must be an integer (got " + n.text + ")");
    return false;
  }
  out = static_cast<int>(v);
  return true;
}

bool Reader::mesh_path(const SNode& n, const std::string& path, const std::filesystem::path& base,
                       std::string& out) {
  if (!n.is_scalar() || n.text.empty()) {
    error(n.loc, path, "expected a mesh file path, got " + describe(n));
    return false;
  }
  const std::filesystem::path p(n.text);
  out = (p.is_absolute() ? p : base / p).lexically_normal().string();
  return true;
}

void Reader::check_mesh(const SourceLoc& loc, const std::string& path, const std::string& file,
                        const std::string& note) {
  if (!meshes_) return;
  try {
    meshes_->load(file);
  } catch (const std::exception& e) {
    std::string why = e.what();
    const std::string prefix = "mesh '" + file + "': ";  // load_mesh names the path
    if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
    error(loc, path, "cannot load mesh '" + file + "': " + why + note);
  }
}

void Reader::render(const SNode& n, const std::string& file, Scene& s) {
  const std::string path = "render";
  RenderConfig& r = s.render;
  if (!open_map(n, path, {"times", "width", "height", "camera", "meshes", "video"})) return;
  r.enabled = true;
  const SNode* t = n.find("times");
  if (!t && !n.find("video"))
    error(n.loc, join(path, "times"), "missing required key 'times' (or 'video')");
  if (t) {
    const std::string tp = join(path, "times");
    if (!t->is_sequence() || t->items.empty()) {
      error(t->loc, tp, "expected a non-empty list of times (s), got " + describe(*t));
    } else {
      r.times.clear();
      std::map<std::string, std::size_t> names;  // snapshot name -> index
      const double hi = duration_ok_ ? s.duration : kInf;
      for (std::size_t i = 0; i < t->items.size(); ++i) {
        const SNode& it = t->items[i];
        double v = 0;
        if (!number(it, join(tp, i), closed(0, hi), v)) continue;
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.2f", v);
        const auto [at, fresh] = names.emplace(buf, i);
        if (!fresh) {
          error(it.loc, join(tp, i),
                "gives the same snapshot name (" + std::string(buf) + " s) as " +
                    join(tp, at->second) + "; times must differ by at least 0.01 s");
          continue;
        }
        r.times.push_back(v);
      }
    }
  }
  if (const SNode* v = n.find("width")) pixels(*v, join(path, "width"), r.width);
  if (const SNode* v = n.find("height")) pixels(*v, join(path, "height"), r.height);
  if (const SNode* v = n.find("video")) video(*v, join(path, "video"), s);
  if (const SNode* c = n.find("camera")) {
    const std::string cp = join(path, "camera");
    if (open_map(*c, cp, {"position", "look_at", "fov"})) {
      RenderCamera cam;
      bool ok = true;
      const SNode* pos = require(*c, cp, "position");
      const SNode* at = require(*c, cp, "look_at");
      ok &= pos && vec3(*pos, join(cp, "position"), closed(-100, 100), cam.position);
      ok &= at && vec3(*at, join(cp, "look_at"), closed(-100, 100), cam.look_at);
      if (const SNode* f = c->find("fov")) ok &= number(*f, join(cp, "fov"), closed(1, 150), cam.fov_deg);
      if (ok && (cam.position - cam.look_at).norm() < 1e-6) {
        error(at->loc, join(cp, "look_at"), "must differ from render.camera.position");
        ok = false;
      }
      if (ok) r.camera = cam;
    }
  }

  // meshes: the scene's (checked where written), the built-in ones for the rest
  const std::filesystem::path base = std::filesystem::path(file).parent_path();
  std::array<const SNode*, 6> link_nodes{};
  const SNode* instrument_node = nullptr;
  const SNode* orifice_node = nullptr;
  const std::string mp = join(path, "meshes");
  if (const SNode* m = n.find("meshes")) {
    if (open_map(*m, mp, {"links", "instrument", "orifice"})) {
      if (const SNode* l = m->find("links")) {
        const std::string lp = join(mp, "links");
        if (list_of(*l, lp, 6, "a list of 6 mesh paths (links 1..6)")) {
          for (std::size_t i = 0; i < 6; ++i)
            if (mesh_path(l->items[i], join(lp, i), base, r.link_meshes[i])) link_nodes[i] = &l->items[i];
        }
      }
      if (const SNode* v = m->find("instrument"))
        if (mesh_path(*v, join(mp, "instrument"), base, r.instrument_mesh)) instrument_node = v;
      if (const SNode* v = m->find("orifice"))
        if (mesh_path(*v, join(mp, "orifice"), base, r.orifice_mesh)) orifice_node = v;
    }
  }
  const std::string builtin = " (a built-in mesh: is KEYHOLE_ASSET_DIR right?)";
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string lp = join(join(mp, "links"), i);
    if (link_nodes[i]) {
      check_mesh(link_nodes[i]->loc, lp, r.link_meshes[i], "");
    } else if (r.link_meshes[i].empty()) {
      if (!meshes_) continue;
      r.link_meshes[i] = meshes_->builtin_link(static_cast<int>(i) + 1);
      check_mesh(n.loc, lp, r.link_meshes[i], builtin);
    }
  }
  if (instrument_node) {
    check_mesh(instrument_node->loc, join(mp, "instrument"), r.instrument_mesh, "");
  } else if (meshes_) {
    r.instrument_mesh = meshes_->builtin_instrument();
    check_mesh(n.loc, join(mp, "instrument"), r.instrument_mesh, builtin);
  }
  if (orifice_node) {
    check_mesh(orifice_node->loc, join(mp, "orifice"), r.orifice_mesh, "");
  } else if (meshes_) {
    r.orifice_mesh = meshes_->builtin_orifice(s.orifice.type);
    if (!r.orifice_mesh.empty()) check_mesh(n.loc, join(mp, "orifice"), r.orifice_mesh, builtin);
  }
  geometry_warnings(n, instrument_node, orifice_node, s);
}

void Reader::video(const SNode& n, const std::string& path, Scene& s) {
  if (!open_map(n, path, {"fps", "speed", "width", "height", "format"})) return;
  VideoConfig v;
  bool ok = true;
  if (const SNode* f = n.find("fps")) ok &= number(*f, join(path, "fps"), closed(1, 120), v.fps);
  if (const SNode* f = n.find("speed")) ok &= number(*f, join(path, "speed"), closed(0.01, 100), v.speed);
  const SNode* w = n.find("width");
  const SNode* h = n.find("height");
  v.width = s.render.width;
  v.height = s.render.height;
  if (w) ok &= pixels(*w, join(path, "width"), v.width);
  if (h) ok &= pixels(*h, join(path, "height"), v.height);
  if (const SNode* f = n.find("format")) {
    const int k = choice(*f, join(path, "format"), {"mp4", "gif"});
    if (k >= 0) v.format = static_cast<VideoFormat>(k);
    ok &= k >= 0;
  }
  // H.264 in yuv420p, the format every player reads, halves the colour planes
  if (ok && v.format == VideoFormat::mp4) {
    for (const auto& [node, key, val] : {std::tuple{w, "width", v.width}, std::tuple{h, "height", v.height}}) {
      if (val % 2 == 0) continue;
      error(node ? node->loc : n.loc, join(path, key),
            "must be even for mp4 (got " + std::to_string(val) + (node ? "" : ", from render." + std::string(key)) + ")");
      ok = false;
    }
  }
  if (ok && duration_ok_) {
    const double frames = std::floor(s.duration * v.fps / v.speed + 1e-9) + 1;
    if (frames > double(kMaxVideoFrames)) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "the video would have %.0f frames per trial (time.duration x fps / speed), above "
                    "%zu: lower fps or raise speed",
                    frames, kMaxVideoFrames);
      error(n.loc, path, buf);
      ok = false;
    }
  }
  if (ok) s.render.video = v;
}

void Reader::geometry_warnings(const SNode& n, const SNode* instrument_node, const SNode* orifice_node,
                               Scene& s) {
  auto warn = [&](const SourceLoc& loc, const std::string& path, const std::string& msg) {
    s.warnings.push_back(Diagnostic{loc, path, msg, true});
  };
  char buf[256];
  const auto normal = [](const std::string& p) { return std::filesystem::path(p).lexically_normal(); };
  if (instrument_node && meshes_ &&
      normal(s.render.instrument_mesh) != normal(meshes_->builtin_instrument())) {
    Eigen::AlignedBox3d b;
    try {
      b = meshes_->bounds(s.render.instrument_mesh);
    } catch (const std::exception&) {
      // check_mesh has reported it
    }
    if (!b.isEmpty() && std::abs(b.max().z() - s.instrument.length) > 1e-3) {
      std::snprintf(buf, sizeof buf,
                    "drawn as given, not scaled: the mesh ends at z = %.4g m along the shaft, the "
                    "tip is at instrument.length = %.4g m (the built-in probe is scaled to it)",
                    b.max().z(), s.instrument.length);
      warn(instrument_node->loc, "render.meshes.instrument", buf);
    }
  }
  if (orifice_node && !(meshes_ && normal(s.render.orifice_mesh) ==
                                        normal(meshes_->builtin_orifice(s.orifice.type)))) {
    const OrificeType t = s.orifice.type;
    if (!orifice::kind_of(t).has_body())
      warn(orifice_node->loc, "render.meshes.orifice",
           std::string("a ") + to_string(t) + " orifice has no body to draw: this mesh is not drawn");
    else
      warn(orifice_node->loc, "render.meshes.orifice",
           "drawn as given on the channel (its +y along orifice.axis), not sized to "
           "orifice.network (the built-in body is)");
  }
  if (s.orifice.type == OrificeType::jacobian)
    warn(n.loc, "render",
         "with a jacobian orifice the tip T is the plant's (T0 + J (W - W0)), not the drawn "
         "probe's end: the red tip marker leaves the probe once W moves");
}

}  // namespace keyhole::scene_detail
