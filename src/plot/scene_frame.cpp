#include "plot/scene_frame.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "render/assets.hpp"
#include "render/mesh.hpp"
#include "render/snapshot.hpp"
#include "render/video.hpp"
#include "robot/kinematics.hpp"

namespace keyhole::render {

namespace {
// lit colours (linear): a light anodised arm, a darker gimbal, an off-white probe
constexpr Rgb kArm{0.55f, 0.60f, 0.68f};
constexpr Rgb kGimbal{0.30f, 0.32f, 0.38f};
constexpr Rgb kClamp{0.42f, 0.42f, 0.46f};
constexpr Rgb kProbe{0.85f, 0.84f, 0.78f};
constexpr Rgb kFoam{0.80f, 0.62f, 0.25f};
constexpr Rgb kJaw{0.36f, 0.38f, 0.42f};
constexpr Rgb kPelvis{0.80f, 0.74f, 0.62f};
constexpr Rgb kTarget{0.05f, 0.85f, 0.10f};
constexpr Rgb kWrist{0.10f, 0.30f, 1.00f};
constexpr Rgb kTip{1.00f, 0.05f, 0.05f};
constexpr Rgb kFulcrum{1.00f, 0.45f, 0.05f};

// the minimal rotation taking unit a onto unit b
Eigen::Matrix3d align(const Vec3& a, const Vec3& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

}  // namespace

SceneMeshes scene_meshes(const Scene& s) {
  SceneMeshes m;
  for (int i = 0; i < 6; ++i) {
    const std::string& given = s.render.link_meshes[static_cast<std::size_t>(i)];
    m.links[static_cast<std::size_t>(i)] = given.empty() ? builtin_link_mesh(i + 1) : given;
  }
  m.instrument = s.render.instrument_mesh.empty() ? builtin_instrument_mesh() : s.render.instrument_mesh;
  m.orifice = s.render.orifice_mesh.empty() ? builtin_orifice_mesh(orifice::kind_of(s.orifice.type).body_mesh(s.orifice.type))
                                            : s.render.orifice_mesh;
  return m;
}

Rgb strain_colour(double strain) {
  const double a = std::isfinite(strain) ? std::clamp(strain / 0.2, -1.0, 1.0) : 0.0;
  const auto f = static_cast<float>(1.0 - std::abs(a));
  if (a < 0) return Rgb{f, f, 1.0f};
  return Rgb{1.0f, f, f};
}

Frame build_frame(const sim::WorldModel& model, const sim::TrialResult& result,
                  const sim::Capture& c) {
  const Scene& s = model.scene;
  const SceneMeshes paths = scene_meshes(s);
  Frame f;
  const robot::Frames fr = robot::forward(model.kin, c.q);

  // the arm and the probe
  for (std::size_t i = 0; i < 6; ++i) {
    const Rgb colour = i < 3 ? kArm : (i < 5 ? kGimbal : kClamp);
    f.meshes.push_back(MeshInstance{paths.links[i], fr.f[i + 1], colour});
  }
  Iso3 probe = fr.f[6];
  probe.linear() = probe.linear() * align(Vec3::UnitZ(), s.instrument.axis.normalized());
  MeshInstance probe_mesh{paths.instrument, probe, kProbe};
  // the built-in probe takes the simulated instrument's length and radius; a scene's
  // own mesh is drawn as given (validation warns when it ends elsewhere)
  if (same_mesh(paths.instrument, builtin_instrument_mesh())) {
    const double across = s.instrument.radius / kProbeMeshRadius;
    probe_mesh.scale = Vec3(across, across, s.instrument.length / kProbeMeshLength);
  }
  f.meshes.push_back(probe_mesh);

  // what the orifice draws of itself: its body (placed by the orifice), the
  // network's springs coloured by strain, the fulcrum's ring and marker
  const orifice::Drawing d = orifice::drawing(model.orifice, c.nodes);
  if (!paths.orifice.empty() && !d.body.mesh.empty()) {
    const bool pelvis = d.body.mesh == "pelvis";
    if (!same_mesh(paths.orifice, builtin_orifice_mesh(orifice::kind_of(s.orifice.type).body_mesh(s.orifice.type)))) {
      f.meshes.push_back(MeshInstance{paths.orifice, d.body.pose, pelvis ? kPelvis : kFoam});
    } else if (pelvis) {
      // the pelvis holds the tissue: its ring grows with where the network is held
      MeshInstance mi{paths.orifice, d.body.pose, kPelvis};
      mi.scale = Vec3::Constant(d.body.holding_radius / kPelvisMeshOuterRadius);
      f.meshes.push_back(mi);
    } else {
      // the foam jaw: the built-in cube placed and sized as each of the body's boxes
      for (const orifice::DrawBody::Box& b : d.body.boxes) {
        MeshInstance mi{paths.orifice, d.body.pose, b.tissue ? kFoam : kJaw};
        mi.pose.translation() = d.body.pose * b.centre;
        mi.scale = b.size;
        f.meshes.push_back(mi);
      }
    }
  }
  f.lines.reserve(f.lines.size() + d.segments.size());
  for (const orifice::DrawSegment& sg : d.segments)
    f.lines.push_back(Segment{sg.a, sg.b, sg.strained ? strain_colour(sg.strain) : kFulcrum});
  for (const orifice::DrawPoint& p : d.points) f.markers.push_back(Marker{p.p, p.radius, kFulcrum});

  // W (inside the probe clamp: a cross along x6, y6 shows it) and the tip
  // the target, with a cross along the robot axes: it often lies inside the probe's
  // head (a jacobian orifice moves T apart from the drawn shaft)
  f.markers.push_back(Marker{c.T_d, 0.005, kTarget});
  for (int k = 0; k < 3; ++k) {
    const Vec3 d = 0.02 * Vec3::Unit(k);
    f.lines.push_back(Segment{c.T_d - d, c.T_d + d, kTarget});
  }
  f.markers.push_back(Marker{c.W, 0.008, kWrist});
  for (int k = 0; k < 2; ++k) {
    const Vec3 d = 0.045 * fr.f[6].linear().col(k);
    f.lines.push_back(Segment{c.W - d, c.W + d, kWrist});
  }
  f.markers.push_back(Marker{c.T, 0.006, kTip});

  // the trail: the logged tip positions up to the capture, then the tip itself
  for (const sim::Sample& smp : result.log) {
    if (smp.t > c.t + 1e-9) break;
    f.trail.push_back(smp.T);
  }
  if (f.trail.empty() || (f.trail.back() - c.T).norm() > 0) f.trail.push_back(c.T);
  return f;
}

namespace {
using Triangle = std::array<Vec3, 3>;

// The orifice's body in the robot frame: the triangles of the meshes the orifice
// draws (the frame's meshes past the arm's six and the probe), posed and scaled.
std::vector<Triangle> body_triangles(const Frame& frame, MeshCache& meshes) {
  std::vector<Triangle> out;
  for (std::size_t i = 7; i < frame.meshes.size(); ++i) {
    const MeshInstance& mi = frame.meshes[i];
    const Mesh* found = nullptr;
    try {
      found = &meshes.get(mi.mesh);
    } catch (const std::exception&) {
      continue;  // a mesh that does not load is not drawn either
    }
    const Mesh& mesh = *found;
    const auto at = [&](std::uint32_t v) {
      const Vec3 p(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]);
      return Vec3(mi.pose * Vec3(mi.scale.cwiseProduct(p)));
    };
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
      out.push_back({at(mesh.indices[t]), at(mesh.indices[t + 1]), at(mesh.indices[t + 2])});
  }
  return out;
}

// Whether a triangle crosses the segment from the eye to p, short of p
// (Moller-Trumbore on the segment's parameter in (0, 1)).
bool blocked(const std::vector<Triangle>& tris, const Vec3& eye, const Vec3& p) {
  const Vec3 d = p - eye;
  for (const Triangle& t : tris) {
    const Vec3 e1 = t[1] - t[0], e2 = t[2] - t[0];
    const Vec3 h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-18) continue;
    const Vec3 s = eye - t[0];
    const double u = s.dot(h) / det;
    if (u < 0.0 || u > 1.0) continue;
    const Vec3 q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0.0 || u + v > 1.0) continue;
    const double along = e2.dot(q) / det;
    if (along > 1e-9 && along < 1.0 - 1e-9) return true;
  }
  return false;
}
}  // namespace

Camera scene_camera(const Scene& scene, const Frame& frame) {
  MeshCache meshes;
  return scene_camera(scene, frame, meshes);
}

Camera scene_camera(const Scene& scene, const Frame& frame, MeshCache& meshes) {
  if (scene.render.camera) {
    Camera cam;
    cam.position = scene.render.camera->position;
    cam.look_at = scene.render.camera->look_at;
    cam.fov_deg = scene.render.camera->fov_deg;
    cam.up = Vec3::UnitZ();
    return cam;
  }
  // fit the instrument, the orifice and the markers, not the whole arm
  Frame fit = frame;
  fit.meshes.clear();
  for (std::size_t i = 6; i < frame.meshes.size(); ++i) fit.meshes.push_back(frame.meshes[i]);
  // from the fixed oblique view unless the orifice's body (the jaw, the pelvis) hides
  // the target or the tip from it; then from the first direction around the scene
  // that sees both (none does: the fixed view)
  const Camera first = default_camera(fit);
  const std::vector<Triangle> body = body_triangles(frame, meshes);
  if (body.empty() || frame.markers.size() < 3) return first;
  const Vec3& target = frame.markers[frame.markers.size() - 3].p;
  const Vec3& tip = frame.markers.back().p;
  const auto sees = [&](const Camera& c) { return !blocked(body, c.position, target) && !blocked(body, c.position, tip); };
  if (sees(first)) return first;
  const Vec3 d0 = default_view_direction();
  for (double elevation : {0.0, 0.35, -0.35, 0.7})
    for (int k : {1, -1, 2, -2, 3, -3, 4, 0}) {
      if (k == 0 && elevation == 0.0) continue;  // the fixed view, tried
      const double a = k * std::numbers::pi / 4.0;
      Vec3 d = Eigen::AngleAxisd(a, Vec3::UnitZ()) * d0;
      const double horizontal = std::hypot(d.x(), d.y());
      const double lift = std::clamp(std::atan2(d.z(), horizontal) + elevation, -1.2, 1.2);
      d = Vec3(d.x() / horizontal * std::cos(lift), d.y() / horizontal * std::cos(lift), std::sin(lift));
      const Camera c = default_camera(fit, d);
      if (sees(c)) return c;
    }
  return first;
}

std::string snapshot_name(const std::string& trial, double t, double duration) {
  // as many integer digits as the scene's longest time, so that a glob sorts by time
  int digits = 1;
  for (double d = std::floor(duration); d >= 10.0 && digits < 9; d /= 10.0) ++digits;
  char buf[64];
  std::snprintf(buf, sizeof buf, "_%0*.2fs.png", digits + 3, t);
  return trial + buf;
}

std::vector<std::pair<double, const sim::Capture*>> snapshot_captures(
    const Scene& scene, const sim::TrialResult& result) {
  std::vector<std::pair<double, const sim::Capture*>> out;
  if (!scene.render.enabled) return out;
  for (double t : scene.render.times) {
    const auto k = std::llround(t / scene.dt);  // the step the trial captured it at
    for (const sim::Capture& c : result.captures) {
      if (std::llround(c.t / scene.dt) == k) {
        out.emplace_back(t, &c);
        break;
      }
    }
  }
  return out;
}

std::size_t write_snapshots(Renderer& renderer, const sim::WorldModel& model,
                            const std::vector<sim::TrialResult>& results,
                            const std::filesystem::path& dir) {
  const Scene& s = model.scene;
  if (!s.render.enabled) return 0;
  std::filesystem::create_directories(dir / "snapshots");
  std::size_t n = 0;
  MeshCache meshes;  // the orifice's body, read once for every snapshot
  for (const sim::TrialResult& r : results) {
    for (const auto& [t, c] : snapshot_captures(s, r)) {
      const Frame frame = build_frame(model, r, *c);
      render_png(renderer, frame, scene_camera(s, frame, meshes), s.render.width, s.render.height,
                 (dir / "snapshots" / snapshot_name(r.name, t, s.duration)).string());
      ++n;
    }
  }
  return n;
}

std::size_t write_video(Renderer& renderer, const sim::WorldModel& model,
                        const sim::TrialResult& result, const std::string& path) {
  const Scene& s = model.scene;
  if (!s.render.enabled || !s.render.video) return 0;
  const VideoConfig& v = *s.render.video;
  // each frame's capture, found by its step as the trial took it
  std::vector<const sim::Capture*> frames;
  std::size_t next = 0;
  for (double t : video_frame_times(s)) {
    const auto k = std::llround(t / s.dt);
    while (next < result.captures.size() && std::llround(result.captures[next].t / s.dt) < k) ++next;
    if (next == result.captures.size()) break;  // the trial stopped before it
    if (std::llround(result.captures[next].t / s.dt) == k) frames.push_back(&result.captures[next]);
  }
  if (frames.empty()) return 0;

  // one camera for the whole video: what the first and the last frame show
  Frame fit = build_frame(model, result, *frames.front());
  const Frame last = build_frame(model, result, *frames.back());
  fit.markers.insert(fit.markers.end(), last.markers.begin(), last.markers.end());
  fit.trail.insert(fit.trail.end(), last.trail.begin(), last.trail.end());
  const Camera cam = scene_camera(s, fit);

  VideoSpec spec;
  spec.width = v.width;
  spec.height = v.height;
  spec.fps = v.fps;
  spec.gif = v.format == VideoFormat::gif;
  std::vector<std::uint8_t> rgb;
  const std::string palette = path + ".palette.png";
  if (spec.gif) {
    // the GIF's 256 colours from every 10th frame: no frame is kept in memory
    VideoSpec ps = spec;
    ps.path = palette;
    ps.palette_pass = true;
    VideoEncoder pal(ps);
    for (std::size_t i = 0; i < frames.size(); i += 10) {
      renderer.render(build_frame(model, result, *frames[i]), cam, v.width, v.height, rgb);
      pal.write(rgb);
    }
    pal.finish();
    spec.palette = palette;
  }
  spec.path = path;
  try {
    VideoEncoder enc(spec);
    for (const sim::Capture* c : frames) {
      renderer.render(build_frame(model, result, *c), cam, v.width, v.height, rgb);
      enc.write(rgb);
    }
    enc.finish();
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(palette, ec);
    throw;
  }
  std::error_code ec;
  std::filesystem::remove(palette, ec);
  return frames.size();
}

std::size_t write_videos(Renderer& renderer, const sim::WorldModel& model,
                         const std::vector<sim::TrialResult>& results,
                         const std::filesystem::path& dir) {
  const Scene& s = model.scene;
  if (!s.render.enabled || !s.render.video) return 0;
  std::filesystem::create_directories(dir / "videos");
  std::size_t n = 0;
  for (const sim::TrialResult& r : results) {
    const std::string path = (dir / "videos" / (r.name + "." + to_string(s.render.video->format))).string();
    n += write_video(renderer, model, r, path) > 0;
  }
  return n;
}

}  // namespace keyhole::render
