// Off-screen rendering: a backend turns a Frame into RGB8 pixels. The EGL
// backend (OpenGL 3.3 core, no display) works on Mesa llvmpipe and on NVIDIA; where
// it cannot start, make_renderer says why and callers run without images.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "render/frame.hpp"

namespace keyhole::render {

class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual std::string name() const = 0;
  // Draws `frame` seen by `camera` into rgb_out: width * height * 3 bytes, tightly
  // packed RGB8 (sRGB-encoded), top row first. Same frame -> identical bytes.
  // Throws std::runtime_error on a GL failure or a mesh that cannot be loaded.
  virtual void render(const Frame& frame, const Camera& camera, int width, int height,
                      std::vector<std::uint8_t>& rgb_out) = 0;
};

// The EGL backend, or nullptr with *why_not (if given) saying what was tried and
// each failure's EGL error code. KEYHOLE_RENDER=null forces nullptr.
std::unique_ptr<Renderer> make_renderer(std::string* why_not = nullptr);

// A camera from a fixed oblique direction that fits the markers, the trail, the
// segments and the mesh origins of `frame` (the instrument and the orifice).
Camera default_camera(const Frame& frame);
// The same framing seen from the unit direction `dir` (from the scene towards the
// camera); default_view_direction() is the fixed oblique view.
Camera default_camera(const Frame& frame, const Vec3& dir);
Vec3 default_view_direction();

// The camera's matrices as the backends use them (double precision; the GL backend
// uploads them as float). Eye coordinates look down -z; depth range near..far.
Eigen::Matrix4d view_matrix(const Camera& camera);
Eigen::Matrix4d projection_matrix(const Camera& camera, int width, int height);

// Pixel (x right, y down, from the image's top-left corner; the centre of pixel
// (i, j) is (i + 0.5, j + 0.5)) where p lands. Points behind the camera give NaN.
Eigen::Vector2d project(const Camera& camera, int width, int height, const Vec3& p);

// A linear 0..1 colour as the 8-bit sRGB value the backends write (clamped).
std::array<std::uint8_t, 3> to_srgb8(const Rgb& c);

}  // namespace keyhole::render
