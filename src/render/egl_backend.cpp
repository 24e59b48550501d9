// The EGL backend: an OpenGL 3.3 core context with no window system (EGL device
// platform first, as NVIDIA wants; Mesa's surfaceless platform next), drawing into
// a 4x multisampled FBO that is resolved into a single-sample one and read back.
#define GL_GLEXT_PROTOTYPES 1
#define EGL_EGLEXT_PROTOTYPES 1

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <stdexcept>
#include <unordered_map>

#include "render/backend.hpp"
#include "render/mesh.hpp"

namespace keyhole::render::detail {

namespace {

std::string hex(unsigned v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X", v);
  return buf;
}

const char* egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "unknown EGL error";
  }
}

std::string egl_err() {
  const EGLint e = eglGetError();
  return std::string(egl_error_name(e)) + " " + hex(unsigned(e));
}

std::string gl_error_name(GLenum e) {
  switch (e) {
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM " + hex(e);
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE " + hex(e);
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION " + hex(e);
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION " + hex(e);
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY " + hex(e);
    default: return "GL error " + hex(e);
  }
}

// throws with every pending GL error, naming the step that raised it
void check_gl(const char* what) {
  std::string errs;
  for (int i = 0; i < 8; ++i) {
    const GLenum e = glGetError();
    if (e == GL_NO_ERROR) break;
    errs += (errs.empty() ? "" : ", ") + gl_error_name(e);
  }
  if (!errs.empty()) throw std::runtime_error(std::string("renderer (EGL/GL): ") + what + ": " + errs);
}

// --- shaders ------------------------------------------------------------------

const char* kLitVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_model;
uniform mat3 u_normal;
uniform mat4 u_view_proj;
out vec3 v_world;
out vec3 v_normal;
void main() {
  vec4 w = u_model * vec4(a_pos, 1.0);
  v_world = w.xyz;
  v_normal = u_normal * a_normal;
  gl_Position = u_view_proj * w;
}
)";

// Blinn-Phong with a key light above the camera and a dim fill from the other side;
// colours are linear and written sRGB-encoded, as to_srgb8 does on the CPU
const char* kLitFs = R"(#version 330 core
in vec3 v_world;
in vec3 v_normal;
uniform vec3 u_colour;
uniform int u_flat;
uniform vec3 u_eye;
uniform vec3 u_key;
uniform vec3 u_fill;
out vec4 o_colour;
vec3 encode(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
  if (u_flat != 0) {
    o_colour = vec4(encode(u_colour), 1.0);
    return;
  }
  vec3 n = normalize(v_normal);
  vec3 v = normalize(u_eye - v_world);
  // shade the side facing the camera (thin or open meshes show their back faces)
  if (dot(n, v) < 0.0) n = -n;
  vec3 h = normalize(u_key + v);
  float diff = max(dot(n, u_key), 0.0);
  float fill = max(dot(n, u_fill), 0.0);
  float spec = pow(max(dot(n, h), 0.0), 48.0) * step(0.0, diff);
  vec3 c = u_colour * (0.18 + 0.72 * diff + 0.22 * fill) + vec3(0.25 * spec);
  o_colour = vec4(encode(c), 1.0);
}
)";

const char* kLineVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_colour;
uniform mat4 u_view_proj;
out vec3 v_colour;
void main() {
  v_colour = a_colour;
  gl_Position = u_view_proj * vec4(a_pos, 1.0);
}
)";

const char* kLineFs = R"(#version 330 core
in vec3 v_colour;
out vec4 o_colour;
vec3 encode(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() { o_colour = vec4(encode(v_colour), 1.0); }
)";

GLuint compile(GLenum type, const char* src, const char* name) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = "";
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw std::runtime_error(std::string("renderer (GL): shader ") + name + " does not compile: " + log);
  }
  return s;
}

GLuint link_program(const char* vs, const char* fs, const char* name) {
  const GLuint v = compile(GL_VERTEX_SHADER, vs, name);
  const GLuint f = compile(GL_FRAGMENT_SHADER, fs, name);
  const GLuint p = glCreateProgram();
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = "";
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    glDeleteProgram(p);
    throw std::runtime_error(std::string("renderer (GL): program ") + name + " does not link: " + log);
  }
  check_gl("linking shaders");
  return p;
}

// --- geometry -----------------------------------------------------------------

// unit icosphere (2 subdivisions, 320 triangles): normals equal positions
Mesh make_icosphere(int subdivisions) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<std::array<float, 3>> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                         {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                         {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<std::uint32_t, 3>> f = {
      {0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
      {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  auto norm = [](std::array<float, 3> p) {
    const float l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    return std::array<float, 3>{p[0] / l, p[1] / l, p[2] / l};
  };
  for (auto& p : v) p = norm(p);
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      if (auto it = mid.find(key); it != mid.end()) return it->second;
      v.push_back(norm({v[a][0] + v[b][0], v[a][1] + v[b][1], v[a][2] + v[b][2]}));
      const auto id = std::uint32_t(v.size() - 1);
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<std::uint32_t, 3>> g;
    for (const auto& tri : f) {
      const std::uint32_t a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                          c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f = std::move(g);
  }
  Mesh m;
  for (const auto& p : v) {
    m.positions.insert(m.positions.end(), p.begin(), p.end());
    m.normals.insert(m.normals.end(), p.begin(), p.end());
  }
  for (const auto& tri : f) m.indices.insert(m.indices.end(), tri.begin(), tri.end());
  return m;
}

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei count = 0;
};

GpuMesh upload(const Mesh& m) {
  GpuMesh g;
  std::vector<float> interleaved;
  interleaved.reserve(m.positions.size() * 2);
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    interleaved.insert(interleaved.end(), &m.positions[3 * i], &m.positions[3 * i] + 3);
    interleaved.insert(interleaved.end(), &m.normals[3 * i], &m.normals[3 * i] + 3);
  }
  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(interleaved.size() * sizeof(float)), interleaved.data(),
               GL_STATIC_DRAW);
  glGenBuffers(1, &g.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(m.indices.size() * sizeof(std::uint32_t)),
               m.indices.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindVertexArray(0);
  g.count = GLsizei(m.indices.size());
  check_gl("uploading a mesh");
  return g;
}

void release(GpuMesh& g) {
  glDeleteBuffers(1, &g.vbo);
  glDeleteBuffers(1, &g.ibo);
  glDeleteVertexArrays(1, &g.vao);
  g = GpuMesh{};
}

Eigen::Matrix4f to_float(const Eigen::Matrix4d& m) { return m.cast<float>(); }

// --- EGL display ----------------------------------------------------------------

// Tries the EGL device platform (every device), then Mesa's surfaceless platform;
// `tried` collects each failure with its EGL error code.
EGLDisplay open_display(std::string& tried, std::string& platform) {
  auto note = [&](const std::string& s) { tried += (tried.empty() ? "" : "; ") + s; };
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_platform_display) {
    note("eglGetProcAddress(eglGetPlatformDisplayEXT) gave null (" + egl_err() +
         "; no EGL_EXT_platform_base: is an EGL vendor library such as libegl-mesa0 installed?)");
    return EGL_NO_DISPLAY;
  }
  auto try_init = [&](EGLDisplay d, const std::string& what) {
    EGLint major = 0, minor = 0;
    if (eglInitialize(d, &major, &minor)) return true;
    note(what + ": eglInitialize failed (" + egl_err() + ")");
    return false;
  };

  // device platform: a GPU (or llvmpipe's software device) with no window system;
  // the calls are tried even where the extension strings miss them, so each
  // failure has its own error code
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (!query_devices) {
    note("device platform: eglGetProcAddress(eglQueryDevicesEXT) gave null (" + egl_err() + ")");
  } else {
    EGLDeviceEXT devices[16];
    EGLint n = 0;
    if (!query_devices(16, devices, &n)) {
      note("device platform: eglQueryDevicesEXT failed (" + egl_err() + ")");
    } else if (n == 0) {
      note("device platform: eglQueryDevicesEXT found no device");
    }
    for (EGLint i = 0; i < n; ++i) {
      const std::string what = "device platform, device " + std::to_string(i);
      EGLDisplay d = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
      if (d == EGL_NO_DISPLAY) {
        note(what + ": eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT) failed (" + egl_err() + ")");
        continue;
      }
      if (!try_init(d, what)) continue;
      platform = "EGL device " + std::to_string(i);
      return d;
    }
  }

  // Mesa's surfaceless platform: llvmpipe or a DRM render node, no device enumeration
  EGLDisplay d = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (d == EGL_NO_DISPLAY) {
    note("surfaceless platform: eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA) failed (" +
         egl_err() + ")");
    return EGL_NO_DISPLAY;
  }
  if (!try_init(d, "surfaceless platform")) return EGL_NO_DISPLAY;
  platform = "EGL surfaceless";
  return d;
}

// --- the renderer -----------------------------------------------------------------

class EglRenderer final : public Renderer {
 public:
  EglRenderer(EGLDisplay dpy, EGLContext ctx, EGLSurface pbuffer, std::string platform)
      : dpy_(dpy), ctx_(ctx), pbuffer_(pbuffer), platform_(std::move(platform)) {
    make_current();
    lit_ = link_program(kLitVs, kLitFs, "lit");
    line_ = link_program(kLineVs, kLineFs, "line");
    sphere_ = upload(make_icosphere(2));
    glGenVertexArrays(1, &line_vao_);
    glBindVertexArray(line_vao_);
    glGenBuffers(1, &line_vbo_);
    glBindBuffer(GL_ARRAY_BUFFER, line_vbo_);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<const void*>(3 * sizeof(float)));
    glBindVertexArray(0);
    GLfloat range[2] = {1, 1};
    glGetFloatv(GL_ALIASED_LINE_WIDTH_RANGE, range);
    line_width_ = std::min(2.0f, range[1]);
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    samples_ = std::clamp(max_samples, 1, 4);
    renderer_string_ = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    check_gl("creating shaders and buffers");
  }

  ~EglRenderer() override {
    if (eglMakeCurrent(dpy_, pbuffer_, pbuffer_, ctx_)) {
      for (auto& [path, g] : meshes_) release(g);
      release(sphere_);
      glDeleteBuffers(1, &line_vbo_);
      glDeleteVertexArrays(1, &line_vao_);
      glDeleteProgram(lit_);
      glDeleteProgram(line_);
      delete_targets();
    }
    eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (pbuffer_ != EGL_NO_SURFACE) eglDestroySurface(dpy_, pbuffer_);
    eglDestroyContext(dpy_, ctx_);
    // no eglTerminate: a platform display is one per process and other renderers
    // may still use it
  }

  std::string name() const override { return "egl (" + platform_ + ", " + renderer_string_ + ")"; }

  void render(const Frame& frame, const Camera& camera, int width, int height,
              std::vector<std::uint8_t>& rgb_out) override {
    if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
      throw std::runtime_error("renderer: bad image size " + std::to_string(width) + "x" +
                               std::to_string(height));
    make_current();
    ensure_targets(width, height);

    // clear to the background as the CPU encodes it, so empty pixels are exact
    const auto bg = to_srgb8(frame.background);
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo_);
    glViewport(0, 0, width, height);
    glClearColor(bg[0] / 255.0f, bg[1] / 255.0f, bg[2] / 255.0f, 1.0f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glEnable(GL_MULTISAMPLE);

    const Eigen::Matrix4f vp =
        to_float(projection_matrix(camera, width, height) * view_matrix(camera));
    const Vec3 eye = camera.position;
    const Vec3 fwd = (camera.look_at - camera.position).normalized();
    Vec3 right = fwd.cross(camera.up);
    if (right.norm() < 1e-9) right = fwd.unitOrthogonal();
    right.normalize();
    const Vec3 up = right.cross(fwd);
    // key light from above-left of the camera, fill from below-right
    const Eigen::Vector3f key = (-fwd + 0.8 * up - 0.5 * right).normalized().cast<float>();
    const Eigen::Vector3f fill = (-fwd - 0.3 * up + 0.9 * right).normalized().cast<float>();

    // lit meshes and markers
    glUseProgram(lit_);
    glUniformMatrix4fv(glGetUniformLocation(lit_, "u_view_proj"), 1, GL_FALSE, vp.data());
    glUniform3f(glGetUniformLocation(lit_, "u_eye"), float(eye.x()), float(eye.y()), float(eye.z()));
    glUniform3fv(glGetUniformLocation(lit_, "u_key"), 1, key.data());
    glUniform3fv(glGetUniformLocation(lit_, "u_fill"), 1, fill.data());
    const GLint u_model = glGetUniformLocation(lit_, "u_model");
    const GLint u_normal = glGetUniformLocation(lit_, "u_normal");
    const GLint u_colour = glGetUniformLocation(lit_, "u_colour");
    const GLint u_flat = glGetUniformLocation(lit_, "u_flat");
    auto draw = [&](const GpuMesh& g, const Eigen::Matrix4d& model, const Rgb& c, bool flat) {
      const Eigen::Matrix4f mf = model.cast<float>();
      const Eigen::Matrix3f nf = model.topLeftCorner<3, 3>().inverse().transpose().cast<float>();
      glUniformMatrix4fv(u_model, 1, GL_FALSE, mf.data());
      glUniformMatrix3fv(u_normal, 1, GL_FALSE, nf.data());
      glUniform3f(u_colour, c.r, c.g, c.b);
      glUniform1i(u_flat, flat ? 1 : 0);
      glBindVertexArray(g.vao);
      glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr);
    };
    for (const MeshInstance& mi : frame.meshes) {
      Eigen::Matrix4d model = mi.pose.matrix();
      model.leftCols<3>() *= mi.scale.asDiagonal();  // scale in the mesh's own axes first
      draw(mesh(mi.mesh), model, mi.colour, mi.flat);
    }
    for (const Marker& m : frame.markers) {
      Eigen::Matrix4d model = Eigen::Matrix4d::Identity();
      model.topLeftCorner<3, 3>() *= std::max(m.radius, 1e-6);
      model.topRightCorner<3, 1>() = m.p;
      draw(sphere_, model, m.colour, false);
    }
    check_gl("drawing meshes");

    // springs and the trail: unlit lines, one colour per vertex
    line_data_.clear();
    auto push = [&](const Vec3& p, const Rgb& c) {
      line_data_.insert(line_data_.end(),
                        {float(p.x()), float(p.y()), float(p.z()), c.r, c.g, c.b});
    };
    for (const Segment& s : frame.lines) {
      push(s.a, s.colour);
      push(s.b, s.colour);
    }
    const auto n_seg = GLsizei(2 * frame.lines.size());
    for (const Vec3& p : frame.trail) push(p, frame.trail_colour);
    if (!line_data_.empty()) {
      glUseProgram(line_);
      glUniformMatrix4fv(glGetUniformLocation(line_, "u_view_proj"), 1, GL_FALSE, vp.data());
      glLineWidth(line_width_);
      glBindVertexArray(line_vao_);
      glBindBuffer(GL_ARRAY_BUFFER, line_vbo_);
      glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(line_data_.size() * sizeof(float)), line_data_.data(),
                   GL_STREAM_DRAW);
      if (n_seg > 0) glDrawArrays(GL_LINES, 0, n_seg);
      if (frame.trail.size() >= 2) glDrawArrays(GL_LINE_STRIP, n_seg, GLsizei(frame.trail.size()));
      check_gl("drawing lines");
    }
    glBindVertexArray(0);

    // resolve the samples and read the pixels back, top row first
    glBindFramebuffer(GL_READ_FRAMEBUFFER, msaa_fbo_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo_);
    glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    check_gl("resolving the multisampled framebuffer (glBlitFramebuffer)");
    glBindFramebuffer(GL_READ_FRAMEBUFFER, resolve_fbo_);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    const std::size_t row = std::size_t(width) * 3;
    readback_.resize(row * std::size_t(height));
    glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, readback_.data());
    check_gl("glReadPixels");
    rgb_out.resize(readback_.size());
    for (int y = 0; y < height; ++y)
      std::memcpy(rgb_out.data() + std::size_t(y) * row,
                  readback_.data() + std::size_t(height - 1 - y) * row, row);
  }

 private:
  void make_current() {
    if (!eglMakeCurrent(dpy_, pbuffer_, pbuffer_, ctx_))
      throw std::runtime_error("renderer (EGL): eglMakeCurrent failed (" + egl_err() + ")");
  }

  const GpuMesh& mesh(const std::string& path) {
    if (auto it = meshes_.find(path); it != meshes_.end()) return it->second;
    const Mesh m = load_mesh(path);  // throws naming the path
    return meshes_.emplace(path, upload(m)).first->second;
  }

  void ensure_targets(int w, int h) {
    if (w == width_ && h == height_) return;
    delete_targets();
    glGenRenderbuffers(1, &msaa_colour_);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_colour_);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples_, GL_RGBA8, w, h);
    glGenRenderbuffers(1, &msaa_depth_);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_depth_);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples_, GL_DEPTH_COMPONENT24, w, h);
    glGenFramebuffers(1, &msaa_fbo_);
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_colour_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, msaa_depth_);
    check_status("multisampled");
    glGenRenderbuffers(1, &resolve_colour_);
    glBindRenderbuffer(GL_RENDERBUFFER, resolve_colour_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glGenFramebuffers(1, &resolve_fbo_);
    glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_colour_);
    check_status("resolve");
    check_gl("creating framebuffers");
    width_ = w;
    height_ = h;
  }

  void check_status(const char* which) {
    const GLenum s = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (s != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error(std::string("renderer (GL): ") + which +
                               " framebuffer incomplete (status " + hex(s) + ")");
  }

  void delete_targets() {
    glDeleteFramebuffers(1, &msaa_fbo_);
    glDeleteFramebuffers(1, &resolve_fbo_);
    glDeleteRenderbuffers(1, &msaa_colour_);
    glDeleteRenderbuffers(1, &msaa_depth_);
    glDeleteRenderbuffers(1, &resolve_colour_);
    msaa_fbo_ = resolve_fbo_ = msaa_colour_ = msaa_depth_ = resolve_colour_ = 0;
    width_ = height_ = 0;
  }

  EGLDisplay dpy_;
  EGLContext ctx_;
  EGLSurface pbuffer_;
  std::string platform_, renderer_string_;
  GLuint lit_ = 0, line_ = 0;
  GpuMesh sphere_;
  GLuint line_vao_ = 0, line_vbo_ = 0;
  GLfloat line_width_ = 1.0f;
  GLint samples_ = 4;
  GLuint msaa_fbo_ = 0, resolve_fbo_ = 0, msaa_colour_ = 0, msaa_depth_ = 0, resolve_colour_ = 0;
  int width_ = 0, height_ = 0;
  std::unordered_map<std::string, GpuMesh> meshes_;
  std::vector<float> line_data_;
  std::vector<std::uint8_t> readback_;
};

}  // namespace

std::unique_ptr<Renderer> make_backend(std::string* why_not) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<Renderer> {
    if (why_not) *why_not = "renderer: no EGL renderer: " + why;
    return nullptr;
  };
  std::string tried, platform;
  EGLDisplay dpy = open_display(tried, platform);
  if (dpy == EGL_NO_DISPLAY) return fail("tried " + tried);
  const std::string via = platform + (tried.empty() ? "" : " (after: " + tried + ")");

  if (!eglBindAPI(EGL_OPENGL_API)) return fail(via + ": eglBindAPI(EGL_OPENGL_API) failed (" + egl_err() + ")");
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT, EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8,
                                   EGL_BLUE_SIZE, 8, EGL_DEPTH_SIZE, 24, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint n_configs = 0;
  if (!eglChooseConfig(dpy, config_attribs, &config, 1, &n_configs) || n_configs < 1)
    return fail(via + ": eglChooseConfig found no OpenGL pbuffer config (" + egl_err() + ")");
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                    EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                    EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, context_attribs);
  if (ctx == EGL_NO_CONTEXT)
    return fail(via + ": eglCreateContext(OpenGL 3.3 core) failed (" + egl_err() + ")");

  // render into FBOs only: no surface where EGL_KHR_surfaceless_context allows it,
  // a 1x1 pbuffer otherwise
  EGLSurface surface = EGL_NO_SURFACE;
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    const std::string first = egl_err();
    const EGLint pb_attribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    surface = eglCreatePbufferSurface(dpy, config, pb_attribs);
    if (surface == EGL_NO_SURFACE || !eglMakeCurrent(dpy, surface, surface, ctx)) {
      const std::string second = egl_err();
      if (surface != EGL_NO_SURFACE) eglDestroySurface(dpy, surface);
      eglDestroyContext(dpy, ctx);
      return fail(via + ": eglMakeCurrent failed without a surface (" + first +
                  ") and with a pbuffer (" + second + ")");
    }
  }
  try {
    return std::make_unique<EglRenderer>(dpy, ctx, surface, platform);
  } catch (const std::exception& e) {
    eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (surface != EGL_NO_SURFACE) eglDestroySurface(dpy, surface);
    eglDestroyContext(dpy, ctx);
    return fail(via + ": " + e.what());
  }
}

}  // namespace keyhole::render::detail
