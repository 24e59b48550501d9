#include "render/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>

#include "render/backend.hpp"

namespace keyhole::render {

std::unique_ptr<Renderer> make_renderer(std::string* why_not) {
  // the null backend on request: runs without images on machines where EGL misbehaves
  if (const char* env = std::getenv("KEYHOLE_RENDER"); env && std::string(env) == "null") {
    if (why_not) *why_not = "renderer: no renderer (forced by KEYHOLE_RENDER=null)";
    return nullptr;
  }
  return detail::make_backend(why_not);
}

Vec3 default_view_direction() { return Vec3(0.62, -0.62, 0.48).normalized(); }

Camera default_camera(const Frame& frame) { return default_camera(frame, default_view_direction()); }

Camera default_camera(const Frame& frame, const Vec3& dir) {
  Camera cam;
  Eigen::AlignedBox3d box;
  for (const Marker& m : frame.markers) {
    box.extend(m.p + Vec3::Constant(m.radius));
    box.extend(m.p - Vec3::Constant(m.radius));
  }
  for (const Vec3& p : frame.trail) box.extend(p);
  for (const Segment& s : frame.lines) {
    box.extend(s.a);
    box.extend(s.b);
  }
  for (const MeshInstance& mi : frame.meshes) box.extend(mi.pose.translation());
  if (box.isEmpty()) return cam;

  // from `dir` (by default a fixed oblique view, front-right, from above, so that
  // snapshots of every trial compare); the distance fits the box's bounding sphere in
  // the vertical field of view (the narrower one for landscape images), with a margin
  // for mesh extents
  const Vec3 centre = box.center();
  const double radius = std::max(0.5 * box.diagonal().norm(), 0.02) + 0.03;
  const double half_fov = 0.5 * cam.fov_deg * std::numbers::pi / 180.0;
  const double dist = radius / std::sin(half_fov);
  cam.look_at = centre;
  cam.position = centre + dist * dir;
  cam.up = Vec3::UnitZ();
  cam.z_near = std::max(0.01, dist - 3.0 * radius);
  cam.z_far = dist + 3.0 * radius;
  return cam;
}

Eigen::Matrix4d view_matrix(const Camera& c) {
  const Vec3 f = (c.look_at - c.position).normalized();
  Vec3 s = f.cross(c.up);
  // an up vector along the view direction: pick any perpendicular one
  if (s.norm() < 1e-9) s = f.cross(std::abs(f.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX());
  s.normalize();
  const Vec3 u = s.cross(f);
  Eigen::Matrix4d v = Eigen::Matrix4d::Identity();
  v.block<1, 3>(0, 0) = s.transpose();
  v.block<1, 3>(1, 0) = u.transpose();
  v.block<1, 3>(2, 0) = -f.transpose();
  v(0, 3) = -s.dot(c.position);
  v(1, 3) = -u.dot(c.position);
  v(2, 3) = f.dot(c.position);
  return v;
}

Eigen::Matrix4d projection_matrix(const Camera& c, int width, int height) {
  const double aspect = double(width) / double(std::max(height, 1));
  const double f = 1.0 / std::tan(0.5 * c.fov_deg * std::numbers::pi / 180.0);
  const double n = c.z_near, fa = c.z_far;
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = f / aspect;
  p(1, 1) = f;
  p(2, 2) = (fa + n) / (n - fa);
  p(2, 3) = 2.0 * fa * n / (n - fa);
  p(3, 2) = -1.0;
  return p;
}

Eigen::Vector2d project(const Camera& c, int width, int height, const Vec3& p) {
  const Eigen::Vector4d clip =
      projection_matrix(c, width, height) * view_matrix(c) * p.homogeneous();
  if (clip.w() <= 0.0) return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double nx = clip.x() / clip.w(), ny = clip.y() / clip.w();
  // GL's viewport maps ndc -1..1 to 0..width (left to right) and 0..height (bottom to
  // top); the backend flips rows so the image's y runs down
  return {0.5 * (nx + 1.0) * width, 0.5 * (1.0 - ny) * height};
}

std::array<std::uint8_t, 3> to_srgb8(const Rgb& c) {
  auto enc = [](float v) {
    const double x = std::clamp(double(v), 0.0, 1.0);
    const double s = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
    return std::uint8_t(std::lround(s * 255.0));
  };
  return {enc(c.r), enc(c.g), enc(c.b)};
}

}  // namespace keyhole::render
