#include "serve/view.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>

#include "orifice/orifice.hpp"
#include "plot/scene_frame.hpp"
#include "render/mesh.hpp"
#include "sensor/sensor.hpp"

namespace keyhole::serve {

namespace {

// 6 significant digits, shortest form; JSON has no NaN: null
void num(std::string& out, double v, int digits = 6) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, digits);
  out.append(buf, r.ptr);
}

void integer(std::string& out, long long v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void vec(std::string& out, const Vec3& v) {
  num(out, v.x());
  out += ',';
  num(out, v.y());
  out += ',';
  num(out, v.z());
}

void rgb(std::string& out, const render::Rgb& c) {
  out += '[';
  num(out, c.r, 4);
  out += ',';
  num(out, c.g, 4);
  out += ',';
  num(out, c.b, 4);
  out += ']';
}

// a JSON string of a file name (the names come from the scene: escape what JSON needs)
void str(std::string& out, const std::string& s) {
  out += '"';
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += ch;
    }
  }
  out += '"';
}

template <class T>
void floats(std::string& out, const std::vector<T>& v) {
  out += '[';
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += ',';
    num(out, double(v[i]));
  }
  out += ']';
}

// the frame's first lines are the network's springs then its anchors (the orifice's
// drawing); zero when the orifice has no network or the capture has no nodes
std::size_t network_lines(const orifice::Wireframe& w, const sim::Capture& c) {
  if (w.nodes == 0 || c.nodes.size() != w.nodes) return 0;
  return w.lines.size();
}

// strain per mille, rounded: the page colours it as render::strain_colour does,
// which saturates at +-200 per mille long before the cap
long long per_mille(double strain) {
  if (!std::isfinite(strain)) return 0;
  return std::llround(std::clamp(strain * 1e3, -1e6, 1e6));
}

}  // namespace

std::string scene_json(const sim::WorldModel& model, const render::Frame& frame, const sim::Capture& c) {
  const Scene& s = model.scene;
  std::string out;
  out.reserve(1 << 18);
  out += R"({"type":"scene","units":"m","background":)";
  rgb(out, frame.background);

  const render::Camera cam = render::scene_camera(s, frame);
  out += R"(,"camera":{"position":[)";
  vec(out, cam.position);
  out += R"(],"look_at":[)";
  vec(out, cam.look_at);
  out += R"(],"up":[)";
  vec(out, cam.up);
  out += R"(],"fov_deg":)";
  num(out, cam.fov_deg);
  out += R"(,"near":)";
  num(out, cam.z_near);
  out += R"(,"far":)";
  num(out, cam.z_far);
  out += '}';

  // each file once, in the order of first use
  std::map<std::string, std::size_t> index;
  std::vector<std::size_t> instance_mesh;
  std::vector<std::string> files;
  for (const render::MeshInstance& mi : frame.meshes) {
    const std::string key = std::filesystem::path(mi.mesh).lexically_normal().string();
    const auto [it, added] = index.emplace(key, files.size());
    if (added) files.push_back(mi.mesh);
    instance_mesh.push_back(it->second);
  }
  out += R"(,"meshes":[)";
  for (std::size_t i = 0; i < files.size(); ++i) {
    const render::Mesh m = render::load_mesh(files[i]);
    if (i) out += ',';
    out += R"({"name":)";
    str(out, std::filesystem::path(files[i]).filename().string());
    out += R"(,"positions":)";
    floats(out, m.positions);
    out += R"(,"normals":)";
    // unit normals: 4 digits shade as well as 6
    out += '[';
    for (std::size_t k = 0; k < m.normals.size(); ++k) {
      if (k) out += ',';
      num(out, double(m.normals[k]), 4);
    }
    out += R"(],"indices":[)";
    for (std::size_t k = 0; k < m.indices.size(); ++k) {
      if (k) out += ',';
      integer(out, m.indices[k]);
    }
    out += "]}";
  }
  out += R"(],"instances":[)";
  for (std::size_t i = 0; i < frame.meshes.size(); ++i) {
    const render::MeshInstance& mi = frame.meshes[i];
    if (i) out += ',';
    out += R"({"mesh":)";
    integer(out, static_cast<long long>(instance_mesh[i]));
    out += R"(,"colour":)";
    rgb(out, mi.colour);
    out += R"(,"scale":[)";
    vec(out, mi.scale);
    out += R"(],"flat":)";
    out += mi.flat ? "true" : "false";
    out += '}';
  }
  out += ']';

  // the network: segment ends index the nodes (< nodes) or the anchors' fixed
  // points (nodes + k)
  const orifice::Wireframe& w = model.wireframe;
  const std::size_t nl = network_lines(w, c);
  if (nl > 0) {
    out += R"(,"network":{"nodes":)";
    integer(out, static_cast<long long>(w.nodes));
    out += R"(,"fixed":[)";
    for (std::size_t k = 0; k < w.fixed.size(); ++k) {
      if (k) out += ',';
      vec(out, w.fixed[k]);
    }
    out += R"(],"segments":[)";
    for (std::size_t k = 0; k < w.lines.size(); ++k) {
      if (k) out += ',';
      integer(out, w.lines[k].first);
      out += ',';
      integer(out, w.lines[k].second);
    }
    out += "]}";
  } else {
    out += R"(,"network":null)";
  }

  // the other lines (a fulcrum's ring, the crosses at the target and W): colours
  out += R"(,"lines":[)";
  for (std::size_t k = nl; k < frame.lines.size(); ++k) {
    if (k > nl) out += ',';
    rgb(out, frame.lines[k].colour);
  }
  out += R"(],"markers":[)";
  for (std::size_t k = 0; k < frame.markers.size(); ++k) {
    if (k) out += ',';
    out += R"({"radius":)";
    num(out, frame.markers[k].radius);
    out += R"(,"colour":)";
    rgb(out, frame.markers[k].colour);
    out += '}';
  }
  // the last three markers are the target, W and the tip (build_frame's order)
  out += R"(],"trail_colour":)";
  rgb(out, frame.trail_colour);
  out += R"(,"trail":[)";
  for (std::size_t k = 0; k < frame.trail.size(); ++k) {
    if (k) out += ',';
    vec(out, frame.trail[k]);
  }
  out += ']';

  // the instrument's physical end in DH frame 6 (the sixth instance's pose): where
  // the hand's force acts (the tip of a physical orifice; the kinematic plant's T
  // moves apart from it)
  out += R"(,"instrument":{"frame_instance":5,"tip_local":[)";
  vec(out, model.kin.tip_local);
  out += "]}";

  // the image's field of view about the tip, in the probe's frame (DH frame 6, the
  // sixth instance's pose)
  const sensor::FieldOfView fov = sensor::field_of_view(s.sensors);
  if (fov.shape != sensor::FovShape::none) {
    out += R"(,"fov":{"frame_instance":5,)";
    if (fov.shape == sensor::FovShape::box) {
      out += R"("shape":"box","half_size":[)";
      vec(out, fov.half_size);
      out += "]}";
    } else {
      out += R"("shape":"cone","axis":[)";
      vec(out, fov.axis);
      out += R"(],"half_angle_deg":)";
      num(out, fov.half_angle_rad * 180.0 / std::numbers::pi);
      out += R"(,"range":)";
      num(out, fov.range);
      out += '}';
    }
  } else {
    out += R"(,"fov":null)";
  }
  out += '}';
  return out;
}

void append_view(const sim::WorldModel& model, const render::Frame& frame, const sim::Capture& c,
                 std::string& out) {
  out += R"("view":{"poses":[)";
  for (std::size_t i = 0; i < frame.meshes.size(); ++i) {
    const Iso3& p = frame.meshes[i].pose;
    if (i) out += ',';
    vec(out, p.translation());
    const Eigen::Quaterniond q(p.linear());
    for (const double v : {q.x(), q.y(), q.z(), q.w()}) {
      out += ',';
      num(out, v);
    }
  }
  out += ']';
  const std::size_t nl = network_lines(model.wireframe, c);
  if (nl > 0) {
    out += R"(,"nodes":[)";
    for (std::size_t k = 0; k < c.nodes.size(); ++k) {
      if (k) out += ',';
      vec(out, c.nodes[k]);
    }
    // the strains the frame's colours came from (the orifice's drawing)
    const orifice::Drawing d = orifice::drawing(model.orifice, c.nodes);
    out += R"(],"strain":[)";
    for (std::size_t k = 0; k < nl && k < d.segments.size(); ++k) {
      if (k) out += ',';
      integer(out, per_mille(d.segments[k].strain));
    }
    out += ']';
  }
  out += R"(,"lines":[)";
  for (std::size_t k = nl; k < frame.lines.size(); ++k) {
    if (k > nl) out += ',';
    vec(out, frame.lines[k].a);
    out += ',';
    vec(out, frame.lines[k].b);
  }
  out += R"(],"markers":[)";
  for (std::size_t k = 0; k < frame.markers.size(); ++k) {
    if (k) out += ',';
    vec(out, frame.markers[k].p);
  }
  out += "]}";
}

std::string scene_json(const sim::Trial& trial) {
  const sim::Capture c = trial.capture_now();
  const render::Frame f = render::build_frame(trial.model(), trial.result_so_far(), c);
  return scene_json(trial.model(), f, c);
}

void append_view(const sim::Trial& trial, std::string& out) {
  const sim::Capture c = trial.capture_now();
  const render::Frame f = render::build_frame(trial.model(), trial.result_so_far(), c);
  append_view(trial.model(), f, c, out);
}

}  // namespace keyhole::serve
