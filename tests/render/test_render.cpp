// The off-screen renderer: pixels land where project() says, renders are
// deterministic, the asset meshes load and lie along their links, bad mesh files and
// a forced null backend fail cleanly, and PNGs read back bit-exact. The GL tests skip
// where no EGL renderer starts; on Mesa llvmpipe they run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <optional>

#include <png.h>
#include <unistd.h>

#include "render/assets.hpp"
#include "render/mesh.hpp"
#include "render/png.hpp"
#include "render/renderer.hpp"
#include "render/snapshot.hpp"

namespace fs = std::filesystem;
using namespace keyhole::render;
using keyhole::Iso3;
using keyhole::Vec3;

namespace {

// whether a temporary of `p` (p.tmp-<pid>-<random>) was left beside it
bool has_temporary(const fs::path& p) {
  for (const auto& e : fs::directory_iterator(p.parent_path()))
    if (e.path().filename().string().rfind(p.filename().string() + ".tmp", 0) == 0) return true;
  return false;
}

const std::string kAssets = std::string(KEYHOLE_SOURCE_DIR) + "/assets";

fs::path temp_dir() {
  // one folder per process: ctest runs the tests of this file in parallel processes
  const fs::path d = fs::temp_directory_path() / ("keyhole_test_render_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::array<std::uint8_t, 3> pixel(const std::vector<std::uint8_t>& rgb, int w, int x, int y) {
  const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

// the marker colours are pure red and pure green: lit, they stay strongly that hue
bool reddish(const std::array<std::uint8_t, 3>& p) { return p[0] > 60 && p[0] > 2 * p[1] && p[0] > 2 * p[2]; }
bool greenish(const std::array<std::uint8_t, 3>& p) { return p[1] > 60 && p[1] > 2 * p[0] && p[1] > 2 * p[2]; }

class GlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    renderer_ = make_renderer(&why);
    if (!renderer_) GTEST_SKIP() << why;
  }
  std::unique_ptr<Renderer> renderer_;
};

Frame two_markers() {
  Frame f;
  f.markers.push_back({Vec3(0.10, 0.02, -0.03), 0.012, Rgb{1.0f, 0.0f, 0.0f}});   // target
  f.markers.push_back({Vec3(-0.06, -0.03, 0.05), 0.010, Rgb{0.0f, 1.0f, 0.0f}});  // tip
  return f;
}

Camera test_camera() {
  Camera c;
  c.position = Vec3(0.45, -0.35, 0.25);
  c.look_at = Vec3(0, 0, 0);
  c.up = Vec3::UnitZ();
  c.fov_deg = 40;
  c.z_near = 0.05;
  c.z_far = 5.0;
  return c;
}

// a frame with a bit of everything: meshes from assets/, springs, a trail, markers
Frame busy_frame() {
  Frame f = two_markers();
  MeshInstance probe;
  probe.mesh = kAssets + "/instrument/probe.obj";
  probe.pose = Iso3(Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitX()));
  probe.pose.translation() = Vec3(0, -0.1, 0);
  f.meshes.push_back(probe);
  MeshInstance jaw;
  jaw.mesh = kAssets + "/orifice/block.obj";
  jaw.pose.translation() = Vec3(0, 0.05, 0);
  jaw.scale = Vec3(0.16, 0.04, 0.08);
  jaw.colour = Rgb{0.8f, 0.5f, 0.3f};
  f.meshes.push_back(jaw);
  for (int i = 0; i < 20; ++i) {
    const double a = 2 * std::numbers::pi * i / 20;
    f.lines.push_back({Vec3(0.05 * std::cos(a), 0.05, 0.05 * std::sin(a)),
                       Vec3(0.08 * std::cos(a), 0.05, 0.08 * std::sin(a)),
                       Rgb{float(i) / 20, 0.2f, 1.0f - float(i) / 20}});
  }
  for (int i = 0; i < 50; ++i) f.trail.push_back(Vec3(0.002 * i, 0.2 + 0.001 * i, 0.001 * i));
  return f;
}

}  // namespace

// --- projection and pixels ----------------------------------------------------------

TEST(Project, CentreOfViewIsImageCentre) {
  const Camera c = test_camera();
  const Eigen::Vector2d p = project(c, 320, 240, c.look_at);
  EXPECT_NEAR(p.x(), 160.0, 1e-9);
  EXPECT_NEAR(p.y(), 120.0, 1e-9);
  // up in the world is up in the image (smaller y)
  EXPECT_LT(project(c, 320, 240, c.look_at + Vec3(0, 0, 0.05)).y(), 120.0);
  EXPECT_TRUE(std::isnan(project(c, 320, 240, c.position + (c.position - c.look_at)).x()));
}

TEST_F(GlTest, MarkersLandWhereProjectSays) {
  const int w = 320, h = 240;
  const Frame f = two_markers();
  const Camera c = test_camera();
  std::vector<std::uint8_t> rgb;
  renderer_->render(f, c, w, h, rgb);
  ASSERT_EQ(rgb.size(), std::size_t(w * h * 3));

  for (int k = 0; k < 2; ++k) {
    auto like = k == 0 ? reddish : greenish;
    const Eigen::Vector2d px = project(c, w, h, f.markers[k].p);
    const int cx = int(std::floor(px.x())), cy = int(std::floor(px.y()));
    ASSERT_TRUE(cx >= 0 && cx < w && cy >= 0 && cy < h);
    EXPECT_TRUE(like(pixel(rgb, w, cx, cy))) << "marker " << k << " centre pixel (" << cx << ", " << cy << ")";
    double sx = 0, sy = 0;
    int n = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (like(pixel(rgb, w, x, y))) {
          sx += x + 0.5;
          sy += y + 0.5;
          ++n;
        }
    ASSERT_GT(n, 20) << "marker " << k;
    EXPECT_NEAR(sx / n, px.x(), 3.0) << "marker " << k;
    EXPECT_NEAR(sy / n, px.y(), 3.0) << "marker " << k;
  }
  // nothing drawn in the corners: the background, exactly
  const auto bg = to_srgb8(f.background);
  for (auto [x, y] : {std::pair{0, 0}, {w - 1, 0}, {0, h - 1}, {w - 1, h - 1}})
    EXPECT_EQ(pixel(rgb, w, x, y), bg) << "corner " << x << ", " << y;
}

TEST_F(GlTest, DefaultCameraFramesTheScene) {
  const int w = 320, h = 240;
  Frame f = two_markers();
  f.trail = {Vec3(0.3, 0.2, 0.1), Vec3(0.31, 0.21, 0.1)};
  const Camera c = default_camera(f);
  for (const Vec3& p : {f.markers[0].p, f.markers[1].p, f.trail[0]}) {
    const Eigen::Vector2d px = project(c, w, h, p);
    EXPECT_TRUE(px.x() > 0.05 * w && px.x() < 0.95 * w && px.y() > 0.05 * h && px.y() < 0.95 * h)
        << px.transpose();
  }
  std::vector<std::uint8_t> rgb;
  renderer_->render(f, c, w, h, rgb);
  const Eigen::Vector2d px = project(c, w, h, f.markers[0].p);
  EXPECT_TRUE(reddish(pixel(rgb, w, int(px.x()), int(px.y()))));
}

TEST_F(GlTest, SameFrameSameBytes) {
  const Frame f = busy_frame();
  const Camera c = default_camera(f);
  std::vector<std::uint8_t> a, b, other;
  renderer_->render(f, c, 200, 150, a);
  renderer_->render(two_markers(), c, 96, 64, other);  // other state in between
  renderer_->render(f, c, 200, 150, b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b);
  // a second renderer, fresh caches, the same bytes
  std::string why;
  auto second = make_renderer(&why);
  ASSERT_TRUE(second) << why;
  std::vector<std::uint8_t> d;
  second->render(f, c, 200, 150, d);
  EXPECT_TRUE(a == d);
}

TEST_F(GlTest, MissingMeshInAFrameThrowsNamingIt) {
  Frame f;
  f.meshes.push_back({"/nonexistent/keyhole/link.obj", Iso3::Identity(), {}});
  std::vector<std::uint8_t> rgb;
  try {
    renderer_->render(f, test_camera(), 64, 48, rgb);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/keyhole/link.obj"), std::string::npos) << e.what();
  }
  // the renderer still works afterwards
  renderer_->render(two_markers(), test_camera(), 64, 48, rgb);
  EXPECT_EQ(rgb.size(), std::size_t(64 * 48 * 3));
}

TEST_F(GlTest, SnapshotWritesAPng) {
  const fs::path p = temp_dir() / "snap.png";
  const Frame f = busy_frame();
  render_png(*renderer_, f, default_camera(f), 160, 120, p.string());
  EXPECT_TRUE(fs::exists(p));
  EXPECT_FALSE(has_temporary(p));
  EXPECT_GT(fs::file_size(p), 100u);
}

// --- meshes ---------------------------------------------------------------------------

struct Bounds {
  Eigen::Vector3d lo, hi, mean;
};

Bounds bounds(const Mesh& m) {
  Bounds b{Eigen::Vector3d::Constant(1e9), Eigen::Vector3d::Constant(-1e9), Eigen::Vector3d::Zero()};
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    const Eigen::Vector3d p(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
    b.lo = b.lo.cwiseMin(p);
    b.hi = b.hi.cwiseMax(p);
    b.mean += p;
  }
  b.mean /= double(m.vertex_count());
  return b;
}

TEST(Mesh, EveryAssetLoads) {
  for (const char* rel : {"apollo/link1.obj", "apollo/link2.obj", "apollo/link3.obj", "apollo/link4.obj",
                          "apollo/link5.obj", "apollo/link6.obj", "instrument/probe.obj",
                          "orifice/block.obj", "orifice/pelvis.obj"}) {
    const Mesh m = load_mesh(kAssets + "/" + rel);
    EXPECT_GT(m.triangle_count(), 10u) << rel;
    EXPECT_EQ(m.positions.size(), m.normals.size()) << rel;
    EXPECT_EQ(m.indices.size() % 3, 0u) << rel;
    for (std::uint32_t i : m.indices) ASSERT_LT(i, m.vertex_count()) << rel;
    for (std::size_t i = 0; i < m.vertex_count(); ++i) {
      const double n = std::hypot(m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]);
      ASSERT_NEAR(n, 1.0, 1e-2) << rel << " vertex " << i;
    }
  }
}

TEST(Mesh, TheCacheReadsEachFileOnceAndKeepsNoFailure) {
  keyhole::render::MeshCache cache;
  const std::string pelvis = kAssets + "/orifice/pelvis.obj";
  const Mesh& a = cache.get(pelvis);
  const Mesh& b = cache.get(pelvis);
  EXPECT_EQ(&a, &b);  // the one kept, not read again
  const Mesh fresh = load_mesh(pelvis);
  EXPECT_EQ(a.positions, fresh.positions);
  EXPECT_EQ(a.indices, fresh.indices);
  const std::string missing = kAssets + "/orifice/no_such_mesh.obj";
  EXPECT_THROW(cache.get(missing), std::runtime_error);
  EXPECT_THROW(cache.get(missing), std::runtime_error);  // still a failure: none was kept
  EXPECT_EQ(&cache.get(pelvis), &a);
}

TEST(Mesh, LinksLieAlongTheirDhFrames) {
  const Bounds l1 = bounds(load_mesh(kAssets + "/apollo/link1.obj"));
  EXPECT_LT(l1.mean.head<2>().norm(), 0.01);  // around the z1 axis

  const Bounds l2 = bounds(load_mesh(kAssets + "/apollo/link2.obj"));
  EXPECT_GE(l2.lo.x(), -0.05);
  EXPECT_LE(l2.hi.x(), 0.30);
  EXPECT_GT(l2.hi.x(), 0.25);
  EXPECT_GT(l2.mean.x(), 0.08);

  const Bounds l3 = bounds(load_mesh(kAssets + "/apollo/link3.obj"));
  EXPECT_LT(l3.mean.y(), -0.08);
  EXPECT_GE(l3.lo.y(), -0.31);
  EXPECT_LE(l3.hi.y(), 0.05);

  for (const char* rel : {"apollo/link4.obj", "apollo/link5.obj", "apollo/link6.obj"}) {
    const Bounds b = bounds(load_mesh(kAssets + "/" + rel));
    EXPECT_LT(b.lo.cwiseAbs().maxCoeff(), 0.12) << rel;  // a gimbal around W
    EXPECT_LT(b.hi.cwiseAbs().maxCoeff(), 0.12) << rel;
  }

  const Bounds pr = bounds(load_mesh(kAssets + "/instrument/probe.obj"));
  EXPECT_LE(pr.lo.z(), 1e-6);
  EXPECT_GE(pr.hi.z(), 0.30 - 1e-6);
  EXPECT_LE(pr.hi.z(), 0.30 + 1e-3);
  EXPECT_LT(std::max(pr.hi.x(), -pr.lo.x()), 0.03);

  // the shaft's radius, as the renderer scales it (assets.hpp)
  const Mesh probe = load_mesh(kAssets + "/instrument/probe.obj");
  int shaft = 0;
  for (std::size_t i = 0; i < probe.vertex_count(); ++i) {
    const double rho = std::hypot(probe.positions[3 * i], probe.positions[3 * i + 1]);
    if (probe.positions[3 * i + 2] > 0.2 || rho < 1e-9) continue;  // the head, the end cap's centre
    ++shaft;
    ASSERT_NEAR(rho, keyhole::render::kProbeMeshRadius, 1e-6);
  }
  EXPECT_GE(shaft, 24);
  EXPECT_NEAR(pr.hi.z(), keyhole::render::kProbeMeshLength, 1e-6);

  const Bounds pel0 = bounds(load_mesh(kAssets + "/orifice/pelvis.obj"));
  EXPECT_LT(pel0.mean.cwiseAbs().maxCoeff(), 0.04);  // centred on the channel
  const Bounds blk = bounds(load_mesh(kAssets + "/orifice/block.obj"));
  EXPECT_EQ(blk.lo, Eigen::Vector3d::Constant(-0.5));  // the unit cube the jaw is drawn from
  EXPECT_EQ(blk.hi, Eigen::Vector3d::Constant(0.5));
  const Bounds pel = bounds(load_mesh(kAssets + "/orifice/pelvis.obj"));
  EXPECT_NEAR(pel.hi.x() - pel.lo.x(), 0.25, 0.05);
}

void expect_throws_naming(const std::string& path) {
  try {
    (void)load_mesh(path);
    FAIL() << "no exception for " << path;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(Mesh, CorruptOrMissingFilesThrow) {
  const fs::path d = temp_dir();
  std::string garbage;
  for (int i = 0; i < 4096; ++i) garbage.push_back(char((i * 7919 + 13) % 256));
  for (const char* name : {"garbage.obj", "garbage.stl"}) {
    std::ofstream(d / name, std::ios::binary) << garbage;
    expect_throws_naming((d / name).string());
  }
  std::ofstream(d / "empty.obj") << "# nothing here\n";
  expect_throws_naming((d / "empty.obj").string());
  std::ofstream(d / "points.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  expect_throws_naming((d / "points.obj").string());
  expect_throws_naming((d / "no_such_mesh.obj").string());
}

// --- backend selection ------------------------------------------------------------------

TEST(MakeRenderer, ForcedNull) {
  const char* old = std::getenv("KEYHOLE_RENDER");
  const std::optional<std::string> saved = old ? std::optional<std::string>(old) : std::nullopt;
  ::setenv("KEYHOLE_RENDER", "null", 1);
  std::string why;
  auto r = make_renderer(&why);
  if (saved) ::setenv("KEYHOLE_RENDER", saved->c_str(), 1); else ::unsetenv("KEYHOLE_RENDER");
  EXPECT_EQ(r, nullptr);
  EXPECT_NE(why.find("KEYHOLE_RENDER=null"), std::string::npos) << why;
}

// --- PNG ---------------------------------------------------------------------------------

TEST(Png, WritesWhatLibpngReadsBack) {
  const int w = 37, h = 23;  // odd sizes: no row padding hides a bug
  std::vector<std::uint8_t> rgb(std::size_t(w) * h * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = std::uint8_t((i * 31 + i / 7) % 256);
  const fs::path p = temp_dir() / "pattern.png";
  write_png(p.string(), w, h, rgb);
  ASSERT_TRUE(fs::exists(p));
  EXPECT_FALSE(has_temporary(p));

  std::ifstream in(p, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  const unsigned char expect[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  EXPECT_EQ(std::memcmp(sig, expect, 8), 0);

  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  ASSERT_TRUE(png_image_begin_read_from_file(&img, p.c_str())) << img.message;
  EXPECT_EQ(int(img.width), w);
  EXPECT_EQ(int(img.height), h);
  img.format = PNG_FORMAT_RGB;
  std::vector<std::uint8_t> back(PNG_IMAGE_SIZE(img));
  ASSERT_TRUE(png_image_finish_read(&img, nullptr, back.data(), 0, nullptr)) << img.message;
  EXPECT_TRUE(back == rgb);
}

TEST(Png, InMemoryIsTheFileByteForByte) {
  const int w = 37, h = 23;
  std::vector<std::uint8_t> rgb(std::size_t(w) * h * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = std::uint8_t((i * 17 + i / 5) % 256);
  const fs::path p = temp_dir() / "memory.png";
  write_png(p.string(), w, h, rgb);
  std::ifstream in(p, std::ios::binary);
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::vector<std::uint8_t> mem = encode_png(w, h, rgb);
  EXPECT_GT(mem.size(), 8u);
  EXPECT_TRUE(mem == file);
  EXPECT_THROW(encode_png(w, h + 1, rgb), std::runtime_error);
}

TEST(Png, FailuresThrowNamingThePath) {
  const std::vector<std::uint8_t> rgb(4 * 4 * 3, 128);
  EXPECT_THROW(write_png("/nonexistent/dir/x.png", 4, 4, rgb), std::runtime_error);
  const fs::path p = temp_dir() / "short.png";
  try {
    write_png(p.string(), 5, 4, rgb);  // buffer too small
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos);
  }
  EXPECT_FALSE(fs::exists(p));
}
