// Frames built from a simulated trial: the target and the tip land where
// project() says, the background shows where nothing is drawn, renders repeat
// exactly; the scene's `render:` keys and their errors; snapshot names.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <string>

#include "io/scene_file.hpp"
#include "plot/scene_frame.hpp"
#include "render/renderer.hpp"
#include "scene/scene.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"
#include "orifice/orifice.hpp"

namespace {

using namespace keyhole;
using render::Camera;
using render::Frame;

std::array<std::uint8_t, 3> px(const std::vector<std::uint8_t>& rgb, int w, int x, int y) {
  const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}
bool reddish(const std::array<std::uint8_t, 3>& p) { return p[0] > 60 && p[0] > 2 * p[1] && p[0] > 2 * p[2]; }
bool greenish(const std::array<std::uint8_t, 3>& p) { return p[1] > 60 && p[1] > 2 * p[0] && p[1] > 2 * p[2]; }

// centroid of the pixels matching `pred` within `r` px of `at`; count in *n
Eigen::Vector2d centroid(const std::vector<std::uint8_t>& rgb, int w, int h, const Eigen::Vector2d& at,
                         int r, bool (*pred)(const std::array<std::uint8_t, 3>&), int* n) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  *n = 0;
  for (int y = std::max(0, int(at.y()) - r); y <= std::min(h - 1, int(at.y()) + r); ++y)
    for (int x = std::max(0, int(at.x()) - r); x <= std::min(w - 1, int(at.x()) + r); ++x)
      if (pred(px(rgb, w, x, y))) {
        sum += Eigen::Vector2d(x + 0.5, y + 0.5);
        ++*n;
      }
  return *n ? Eigen::Vector2d(sum / *n) : at;
}

// the default robot and jacobian orifice, one short trial moving the tip 30 mm in x
Scene small_scene() {
  Scene s = default_scene();
  s.name = "frame_test";
  s.duration = 0.05;
  s.log_dt = 0.01;
  s.render.enabled = true;
  s.render.times = {0.0, 0.03};
  s.render.width = 320;
  s.render.height = 240;
  TrialConfig t;
  t.name = "move";
  t.delta_T = Vec3(0.03, 0, 0);
  t.controller = s.controller;
  s.trials = {t};
  return s;
}

TEST(SceneFrame, BuiltFromATrial) {
  const Scene s = small_scene();
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
  const auto caps = render::snapshot_captures(s, r);
  ASSERT_EQ(caps.size(), 2u);
  EXPECT_EQ(caps[0].first, 0.0);
  EXPECT_NEAR(caps[1].second->t, 0.03, 1e-9);
  const Frame f = render::build_frame(m, r, *caps[1].second);
  ASSERT_EQ(f.meshes.size(), 7u);  // 6 links and the probe; a jacobian orifice has no body
  for (const auto& mi : f.meshes) EXPECT_TRUE(std::filesystem::exists(mi.mesh)) << mi.mesh;
  // the probe sits at W, the tip 0.30 m along it at t = 0
  const Frame f0 = render::build_frame(m, r, *caps[0].second);
  EXPECT_LT((f0.meshes[6].pose.translation() - m.W0).norm(), 1e-9);
  EXPECT_LT((f0.meshes[6].pose * Vec3(0, 0, 0.30) - m.T0).norm(), 1e-6);
  // target, W, tip markers; the trail runs from T0 up to the capture's T
  ASSERT_GE(f.markers.size(), 3u);
  EXPECT_LT((f.markers.front().p - (m.T0 + Vec3(0.03, 0, 0))).norm(), 1e-9);
  EXPECT_LT((f.markers.back().p - caps[1].second->T).norm(), 1e-12);
  ASSERT_GE(f.trail.size(), 3u);
  EXPECT_LT((f.trail.front() - r.log.front().T).norm(), 1e-12);
  EXPECT_LT((f.trail.back() - caps[1].second->T).norm(), 1e-12);
}

TEST(SceneFrame, SpringsColouredByStrain) {
  const auto b = render::strain_colour(-0.5), w = render::strain_colour(0.0), rd = render::strain_colour(0.2);
  EXPECT_EQ(b.b, 1.0f);
  EXPECT_EQ(b.r, 0.0f);
  EXPECT_EQ(w.r + w.g + w.b, 3.0f);
  EXPECT_EQ(rd.r, 1.0f);
  EXPECT_EQ(rd.g, 0.0f);

  Scene s = small_scene();
  s.orifice = orifice::default_config(OrificeType::foam);
  s.settle = 0.3;  // the probe pushes the channel wall out while it settles
  s.render.times = {0.0};
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
  ASSERT_EQ(r.captures.size(), 1u);
  const Frame f = render::build_frame(m, r, r.captures[0]);
  EXPECT_EQ(f.meshes.size(), 11u);  // and the foam jaw: two foam bands and two blocks
  // the bands run from the channel wall out to where the network is held, along the
  // channel; the blocks lie beyond (the unit cube's corners, placed)
  const double outer = orifice::number(s.orifice, "outer_radius");
  const double wall = orifice::record_number(s.orifice, 0, "wall_radius");
  const double length = orifice::record_number(s.orifice, 0, "length");
  for (std::size_t i = 7; i < 11; ++i) {
    const auto& mi = f.meshes[i];
    double r_lo = 1e9, r_hi = 0, a_lo = 1e9, a_hi = -1e9;
    for (int c = 0; c < 8; ++c) {
      const Vec3 corner(c & 1 ? 0.5 : -0.5, c & 2 ? 0.5 : -0.5, c & 4 ? 0.5 : -0.5);
      const Vec3 p = mi.pose * Vec3(mi.scale.cwiseProduct(corner)) - m.orifice.entry;
      const double along = p.dot(m.orifice.axis);
      const Vec3 across = p - along * m.orifice.axis;
      const double x = std::abs(across.dot(mi.pose.linear().col(0)));
      r_lo = std::min(r_lo, x), r_hi = std::max(r_hi, x);
      a_lo = std::min(a_lo, along), a_hi = std::max(a_hi, along);
    }
    const bool band = i < 9;
    EXPECT_NEAR(r_lo, band ? wall : outer, 1e-12) << i;
    EXPECT_NEAR(r_hi, band ? outer : outer + 0.05, 1e-12) << i;
    EXPECT_NEAR(a_lo, 0.0, 1e-12) << i;
    EXPECT_NEAR(a_hi, length, 1e-12) << i;
  }
  EXPECT_EQ(f.lines.size(), orifice::wireframe(m.orifice).lines.size() + 5);  // + the target's and W's crosses
  // the probe (11 mm) in a 9 mm channel: some springs are not white
  int coloured = 0;
  for (const auto& l : f.lines) coloured += (l.colour.r < 0.99f || l.colour.b < 0.99f || l.colour.g < 0.99f);
  EXPECT_GT(coloured, 10);
}

// The pelvis grows with where the rectal network is held, at the channel entry.
TEST(SceneFrame, PelvisSizedAndPlacedFromTheOrifice) {
  for (double outer : {0.05, 0.08}) {
    Scene s = small_scene();
    s.orifice = orifice::default_config(OrificeType::rectal);
    orifice::set(s.orifice, "outer_radius", outer);
    s.settle = 0.0;
    s.render.times = {0.0};
    const sim::WorldModel m = sim::build_model(s);
    const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
    ASSERT_EQ(r.captures.size(), 1u);
    const Frame f = render::build_frame(m, r, r.captures[0]);
    ASSERT_EQ(f.meshes.size(), 8u);
    EXPECT_EQ(f.meshes[7].scale, Vec3::Constant(outer / 0.05));
    EXPECT_LT((f.meshes[7].pose.translation() - s.orifice.point).norm(), 1e-12);
    EXPECT_LT((f.meshes[7].pose.linear() * Vec3::UnitY() - s.orifice.axis).norm(), 1e-12);
  }
}

TEST(SceneFrame, SnapshotNames) {
  EXPECT_EQ(render::snapshot_name("adaptive", 2.5, 20.0), "adaptive_02.50s.png");
  EXPECT_EQ(render::snapshot_name("tip_x", 0.0, 9.99), "tip_x_0.00s.png");
  EXPECT_EQ(render::snapshot_name("a", 15.0, 15.0), "a_15.00s.png");
  EXPECT_EQ(render::snapshot_name("a", 0.5, 100.0), "a_000.50s.png");
  EXPECT_EQ(render::snapshot_name("a", 1e5, 1e5), "a_100000.00s.png");
  // sorted as text, in time order
  std::vector<std::string> names;
  for (double t : {10.0, 2.0, 0.5, 19.99, 0.0}) names.push_back(render::snapshot_name("adaptive", t, 20.0));
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"adaptive_00.00s.png", "adaptive_00.50s.png", "adaptive_02.00s.png",
                                             "adaptive_10.00s.png", "adaptive_19.99s.png"}));
}

TEST(SceneFrame, RenderedMarkersLandWhereProjected) {
  std::string why;
  auto renderer = render::make_renderer(&why);
  if (!renderer) GTEST_SKIP() << why;
  Scene s = small_scene();
  s.render.times = {0.0};
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
  ASSERT_EQ(r.captures.size(), 1u);
  const sim::Capture& c = r.captures[0];
  const Frame f = render::build_frame(m, r, c);
  // in front of the probe's head, above it: the tip marker pokes out of the head's
  // end towards the camera, the target is 30 mm to the side in free space
  Camera cam;
  cam.position = c.T + Vec3(0.02, 0.30, 0.10);
  cam.look_at = 0.5 * (c.T + c.T_d);
  cam.up = Vec3::UnitZ();
  cam.fov_deg = 30;
  const int w = s.render.width, h = s.render.height;
  std::vector<std::uint8_t> a, b;
  renderer->render(f, cam, w, h, a);
  ASSERT_EQ(a.size(), std::size_t(w) * h * 3);

  const Eigen::Vector2d pt = render::project(cam, w, h, c.T), pd = render::project(cam, w, h, c.T_d);
  ASSERT_GT((pt - pd).norm(), 30.0) << "the markers must be apart for this test";
  int nt = 0, nd = 0;
  const Eigen::Vector2d ct = centroid(a, w, h, pt, 20, reddish, &nt);
  const Eigen::Vector2d cd = centroid(a, w, h, pd, 20, greenish, &nd);
  EXPECT_GT(nt, 10);
  EXPECT_GT(nd, 10);
  EXPECT_LT((ct - pt).norm(), 3.0) << "tip at " << ct.transpose() << ", projected " << pt.transpose();
  EXPECT_LT((cd - pd).norm(), 3.0) << "target at " << cd.transpose() << ", projected " << pd.transpose();
  EXPECT_TRUE(reddish(px(a, w, int(pt.x()), int(pt.y()))));
  EXPECT_TRUE(greenish(px(a, w, int(pd.x()), int(pd.y()))));

  // nothing drawn in the top-left corner: the background, exactly
  const auto bg = render::to_srgb8(f.background);
  EXPECT_EQ(px(a, w, 0, 0), bg);
  EXPECT_EQ(px(a, w, 2, 2), bg);

  renderer->render(f, cam, w, h, b);
  EXPECT_TRUE(a == b) << "two renders of the same state differ";
}

// Whether a pixel is not the background: the probe drawn flat over it.
double coverage(const std::array<std::uint8_t, 3>& p, const std::array<std::uint8_t, 3>& bg,
                const std::array<std::uint8_t, 3>& fg) {
  // the multisample resolve averages the encoded values: the fraction covered
  return double(int(p[0]) - int(bg[0])) / double(int(fg[0]) - int(bg[0]));
}

// Three instruments, three pictures: the drawn probe ends at the simulated tip T
// and is as wide as the simulated shaft. The probe is drawn alone, in a flat
// colour, seen from the side by a camera put on the plane through T normal to the
// shaft: the whole probe lies on one side of that plane and touches it at its tip
// only, so its last covered column is T's and its width across the shaft is
// 2 f r / sqrt(D^2 - r^2) at every column (f the focal length in pixels, D the
// camera's distance from the shaft's axis).
TEST(SceneFrame, DrawnProbeEndsAtTheSimulatedTip) {
  std::string why;
  auto renderer = render::make_renderer(&why);
  if (!renderer) GTEST_SKIP() << why;
  struct Case {
    double length, radius;
  };
  for (const Case k : {Case{0.25, 0.008}, Case{0.30, 0.011}, Case{0.35, 0.014}}) {
    SCOPED_TRACE("instrument.length " + std::to_string(k.length));
    Scene s = small_scene();
    s.instrument.length = k.length;
    s.instrument.radius = k.radius;
    s.orifice = orifice::default_config(OrificeType::fulcrum);  // T is the shaft's end, and moves
    s.settle = 0.05;
    s.render.times = {0.04};
    s.render.width = 640;
    s.render.height = 480;
    const sim::WorldModel m = sim::build_model(s);
    const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
    ASSERT_EQ(r.captures.size(), 1u);
    const sim::Capture& c = r.captures[0];
    ASSERT_GT((c.T - m.T0).norm(), 1e-4) << "the tip must have moved";
    ASSERT_NEAR((c.T - c.W).norm(), k.length, 1e-9);

    Frame f = render::build_frame(m, r, c);
    Frame probe;
    probe.background = f.background;
    probe.meshes = {f.meshes.at(6)};
    probe.meshes[0].flat = true;
    probe.meshes[0].colour = render::Rgb{1.0f, 1.0f, 1.0f};

    // the camera from the simulated W and T only
    const Vec3 u = (c.T - c.W).normalized();
    const Vec3 nrm = u.unitOrthogonal();
    const double D = 0.5;
    Camera cam;
    cam.position = c.T + D * nrm;
    cam.look_at = c.T;
    cam.up = nrm.cross(u);  // the image's x runs along +u: the probe lies left of T
    cam.fov_deg = 40;
    const int w = 640, h = 480;
    std::vector<std::uint8_t> rgb;
    renderer->render(probe, cam, w, h, rgb);
    const auto bg = render::to_srgb8(probe.background);
    const auto fg = render::to_srgb8(probe.meshes[0].colour);
    const Eigen::Vector2d pt = render::project(cam, w, h, c.T);

    // the tip: the right edge of the last column with any probe in it, and the mean
    // row of that column's probe pixels
    int last = -1;
    for (int x = 0; x < w; ++x)
      for (int y = 0; y < h; ++y)
        if (px(rgb, w, x, y) != bg) last = std::max(last, x);
    ASSERT_GE(last, 0) << "nothing drawn";
    double rows = 0, weight = 0;
    for (int y = 0; y < h; ++y) {
      const double a = coverage(px(rgb, w, last, y), bg, fg);
      rows += a * (y + 0.5);
      weight += a;
    }
    EXPECT_LE(std::abs((last + 1) - pt.x()), 1.0) << "drawn tip column " << last + 1 << ", T at " << pt.x();
    EXPECT_LE(std::abs(rows / weight - pt.y()), 1.0) << "drawn tip row " << rows / weight << ", T at " << pt.y();

    // the shaft's width at 40 % of its length from W
    const Eigen::Vector2d ps = render::project(cam, w, h, c.W + 0.4 * k.length * u);
    double width = 0;
    for (int y = 0; y < h; ++y) width += coverage(px(rgb, w, int(ps.x()), y), bg, fg);
    const double focal = 0.5 * h / std::tan(0.5 * cam.fov_deg * std::numbers::pi / 180.0);
    const double expected = 2.0 * focal * k.radius / std::sqrt(D * D - k.radius * k.radius);
    EXPECT_LE(std::abs(width - expected), 1.0) << "shaft " << width << " px wide, expected " << expected;
  }
}

TEST(SceneFrame, DefaultCameraSeesTheInstrument) {
  Scene s = small_scene();
  s.render.times = {0.0};
  const sim::WorldModel m = sim::build_model(s);
  const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
  const Frame f = render::build_frame(m, r, r.captures[0]);
  const Camera cam = render::scene_camera(s, f);
  for (const Vec3& p : {m.W0, m.T0, Vec3(m.T0 + Vec3(0.03, 0, 0))}) {
    const Eigen::Vector2d q = render::project(cam, s.render.width, s.render.height, p);
    EXPECT_GT(q.x(), 0);
    EXPECT_LT(q.x(), s.render.width);
    EXPECT_GT(q.y(), 0);
    EXPECT_LT(q.y(), s.render.height);
  }
  s.render.camera = RenderCamera{Vec3(1, 2, 3), Vec3(0, 0, 0), 55};
  const Camera given = render::scene_camera(s, f);
  EXPECT_EQ(given.position, Vec3(1, 2, 3));
  EXPECT_EQ(given.fov_deg, 55);
}

// The default camera sees the target past the orifice's body (the foam jaw, the
// pelvis): in every snapshot of the shipped tissue scenes, and of foam scenes whose
// orifice is moved and turned, the pixels where the target is drawn are the same
// with and without the body drawn. Without the choice of a view the fixed one looks
// at some of them through the jaw's steel block.
TEST(SceneFrame, DefaultCameraSeesTheTargetPastTheOrificesBody) {
  std::string why;
  auto renderer = render::make_renderer(&why);
  if (!renderer) GTEST_SKIP() << why;
  const std::string dir = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/";
  const std::vector<std::string> shortly = {"time.duration=0.5", "time.settle=0.2", "render.times=[0, 0.5]",
                                            "render.width=320", "render.height=240"};
  struct Case {
    std::string scene;
    std::vector<std::string> set;
  };
  const std::vector<Case> cases = {
      {"orifices/foam.yaml", {}},
      {"orifices/rectal.yaml", {}},
      {"tracking/rectal_prostate.yaml", {}},
      // the jaw moved towards the tip, then towards the wrist; then turned about the shaft
      {"orifices/foam.yaml", {"orifice.point=[0.25, 0.235, -0.3]"}},
      {"orifices/foam.yaml", {"orifice.point=[0.25, 0.27, -0.3]"}},
      {"orifices/foam.yaml", {"orifice.point=[0.25, 0.27, -0.3]", "orifice.axis=[0.3, 1, 0.3]"}},
      {"orifices/foam.yaml", {"orifice.point=[0.25, 0.12, -0.3]"}},
      {"orifices/foam.yaml", {"orifice.point=[0.25, 0.2, -0.3]", "orifice.axis=[0.25, 1, 0.2]"}},
      {"orifices/foam.yaml", {"orifice.point=[0.25, 0.2, -0.3]", "orifice.axis=[-0.3, 1, -0.25]"}},
  };
  int checked = 0;
  for (const Case& k : cases) {
    std::vector<std::string> set = shortly;
    set.insert(set.end(), k.set.begin(), k.set.end());
    Scene s = load_scene(dir + k.scene, set);
    s.trials.resize(1);
    const sim::WorldModel m = sim::build_model(s);
    const sim::TrialResult r = sim::run_trial(m, s.trials[0]);
    ASSERT_FALSE(r.captures.empty()) << k.scene;
    for (const sim::Capture& c : r.captures) {
      const Frame f = render::build_frame(m, r, c);
      ASSERT_GT(f.meshes.size(), 7u) << k.scene << ": the orifice draws a body";
      Frame bare = f;
      bare.meshes.resize(7);  // the arm and the probe only
      const Camera cam = render::scene_camera(s, f);
      const int w = s.render.width, h = s.render.height;
      std::vector<std::uint8_t> a, b;
      renderer->render(f, cam, w, h, a);
      renderer->render(bare, cam, w, h, b);
      const Eigen::Vector2d q = render::project(cam, w, h, c.T_d);
      ASSERT_TRUE(q.x() > 2 && q.x() < w - 3 && q.y() > 2 && q.y() < h - 3) << k.scene << ": the target is in view";
      int differ = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          differ += px(a, w, int(q.x()) + dx, int(q.y()) + dy) != px(b, w, int(q.x()) + dx, int(q.y()) + dy);
      EXPECT_EQ(differ, 0) << k.scene << (k.set.empty() ? "" : " with " + k.set.back()) << " at t = " << c.t
                           << ": the orifice's body covers the target";
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2 * static_cast<int>(cases.size()));
}

// ---- the scene's render: section -------------------------------------------------

const std::string kScene = std::string(KEYHOLE_SOURCE_DIR) + "/scenes/scene_render_test.yaml";

std::string scene_text(const std::string& render) {
  return "time: {duration: 2.0, dt: 0.001}\n"
         "trials:\n"
         "  - {name: a, delta_T: [0.01, 0, 0]}\n" +
         render;
}

TEST(SceneRender, KeysRead) {
  const Scene s = parse_scene(scene_text("render:\n"
                                         "  times: [0, 0.5, 2]\n"
                                         "  width: 320\n"
                                         "  height: 200\n"
                                         "  camera: {position: [1, -1, 0.5], look_at: [0.25, 0.2, -0.3], fov: 35}\n"),
                              kScene);
  EXPECT_TRUE(s.render.enabled);
  EXPECT_EQ(s.render.times, (std::vector<double>{0, 0.5, 2}));
  EXPECT_EQ(s.render.width, 320);
  EXPECT_EQ(s.render.height, 200);
  ASSERT_TRUE(s.render.camera);
  EXPECT_EQ(s.render.camera->fov_deg, 35);
  EXPECT_EQ(s.render.camera->position, Vec3(1, -1, 0.5));
  // built-in meshes when none are named
  EXPECT_NE(s.render.instrument_mesh.find("instrument/probe.obj"), std::string::npos);
  EXPECT_NE(s.render.link_meshes[5].find("apollo/link6.obj"), std::string::npos);
  EXPECT_TRUE(s.render.orifice_mesh.empty());  // a jacobian orifice has none

  const Scene none = parse_scene(scene_text(""), kScene);
  EXPECT_FALSE(none.render.enabled);
}

TEST(SceneRender, RelativeMeshPathsFromTheSceneFolder) {
  const Scene s = parse_scene(scene_text("render:\n"
                                         "  times: [0]\n"
                                         "  meshes: {instrument: ../assets/instrument/probe.obj}\n"),
                              kScene);
  EXPECT_EQ(std::filesystem::path(s.render.instrument_mesh),
            std::filesystem::path(std::string(KEYHOLE_SOURCE_DIR) + "/assets/instrument/probe.obj").lexically_normal());
}

std::vector<std::string> errors(const std::string& text) {
  try {
    parse_scene(text, kScene);
  } catch (const SceneError& e) {
    std::vector<std::string> out;
    for (const auto& d : e.diagnostics()) out.push_back(d.str());
    return out;
  }
  return {};
}

bool has(const std::vector<std::string>& errs, const std::string& needle) {
  for (const auto& e : errs)
    if (e.find(needle) != std::string::npos) return true;
  return false;
}

TEST(SceneRender, Errors) {
  auto e = errors(scene_text("render:\n  times: [0, 3]\n"));
  EXPECT_TRUE(has(e, ":5:")) << (e.empty() ? "" : e[0]);
  EXPECT_TRUE(has(e, "error: render.times.1: must be <= 2"));
  EXPECT_TRUE(has(errors(scene_text("render:\n  times: []\n")), "render.times: expected a non-empty list"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0], width: 8}\n")), "render.width: must be >= 16"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0], height: 100.5}\n")), "render.height: must be an integer"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0], camera: {position: [1, 0, 0], look_at: [0, 0, 0], fov: 170}}\n")),
                  "render.camera.fov: must be <= 150"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0], camera: {look_at: [0, 0, 0]}}\n")),
                  "render.camera.position: missing required key"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0, 0.001]}\n")), "render.times.1: gives the same snapshot name"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0], zoom: 2}\n")), "render.zoom: unknown key"));
  EXPECT_TRUE(has(errors(scene_text("render: {times: [0], meshes: {links: [a.obj]}}\n")),
                  "render.meshes.links: expected a list of 6 mesh paths"));
  e = errors(scene_text("render:\n  times: [0]\n  meshes:\n    instrument: no_such_probe.obj\n"));
  EXPECT_TRUE(has(e, "scene_render_test.yaml:7:17: error: render.meshes.instrument: cannot load mesh '"))
      << (e.empty() ? "" : e[0]);
}

std::vector<std::string> warnings(const std::string& text) {
  std::vector<std::string> out;
  for (const auto& d : parse_scene(text, kScene).warnings) out.push_back(d.str());
  return out;
}

// What the pictures cannot show as simulated is a located warning, never an error.
TEST(SceneRender, WarnsOfWhatItCannotDraw) {
  const std::string probe = std::string(KEYHOLE_SOURCE_DIR) + "/assets/instrument/probe.obj";
  const std::string foam = "orifice: {type: foam}\ntime: {duration: 1.0, settle: 0}\n"
                           "trials:\n  - {name: a, delta_T: [0.01, 0, 0]}\n";
  // the built-in meshes are drawn as simulated: nothing to say
  EXPECT_TRUE(warnings(foam + "render: {times: [0]}\n").empty());
  EXPECT_TRUE(warnings(foam + "render: {times: [0], meshes: {instrument: " + probe + "}}\n").empty());
  // the built-in file named is still the built-in probe, scaled
  EXPECT_TRUE(warnings("instrument: {length: 0.35}\n" + foam +
                       "render: {times: [0], meshes: {instrument: ../assets/instrument/probe.obj}}\n")
                  .empty());
  // the scene's own probe (a copy of the built-in one) ends at 0.30 m, not at L
  const auto dir = std::filesystem::temp_directory_path() / ("keyhole_warn_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(probe, dir / "mine.obj", std::filesystem::copy_options::overwrite_existing);
  auto w = warnings("instrument: {length: 0.35}\n" + foam + "render:\n  times: [0]\n  meshes: {instrument: " +
                    (dir / "mine.obj").string() + "}\n");
  std::filesystem::remove_all(dir);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_TRUE(has(w, "scene_render_test.yaml:8:24: warning: render.meshes.instrument: drawn as given, "
                     "not scaled: the mesh ends at z = 0.3 m along the shaft, the tip is at "
                     "instrument.length = 0.35 m")) << w[0];
  // a body for an orifice that has none; the jacobian plant's tip
  w = warnings(scene_text("orifice: {type: fulcrum}\nrender: {times: [0], meshes: {orifice: " + probe + "}}\n"));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_TRUE(has(w, "warning: render.meshes.orifice: a fulcrum orifice has no body to draw")) << w[0];
  w = warnings(scene_text("render: {times: [0]}\n"));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_TRUE(has(w, ":4:9: warning: render: with a jacobian orifice the tip T is the plant's")) << w[0];
  EXPECT_TRUE(warnings(scene_text("")).empty());
}

TEST(ScenePlots, FormatsRead) {
  EXPECT_EQ(parse_scene(scene_text(""), kScene).plots.formats, (std::vector<std::string>{"png"}));
  EXPECT_EQ(parse_scene(scene_text("plots: {formats: [pdf, svg, png]}\n"), kScene).plots.formats,
            (std::vector<std::string>{"pdf", "svg", "png"}));
  // read back from the resolved scene
  const Scene r = parse_scene(resolved_yaml(parse_scene(scene_text("plots: {formats: [svg]}\n"), kScene)), kScene);
  EXPECT_EQ(r.plots.formats, (std::vector<std::string>{"svg"}));
  auto e = errors(scene_text("plots:\n  formats: [png, eps]\n"));
  EXPECT_TRUE(has(e, "scene_render_test.yaml:5:18: error: plots.formats.1: expected png, pdf or svg, got 'eps'"))
      << (e.empty() ? "" : e[0]);
  EXPECT_TRUE(has(errors(scene_text("plots: {formats: [pdf, pdf]}\n")), "plots.formats.1: 'pdf' is already in the list"));
  EXPECT_TRUE(has(errors(scene_text("plots: {formats: []}\n")), "plots.formats: expected a non-empty list"));
  EXPECT_TRUE(has(errors(scene_text("plots: {format: png}\n")), "plots.format: unknown key"));
  EXPECT_TRUE(has(errors(scene_text("plots: {}\n")), "plots.formats: missing required key"));
}

TEST(SceneRender, VideoKeysAndFrameTimes) {
  const Scene s = parse_scene(scene_text("render:\n  width: 320\n  height: 200\n"
                                         "  video: {fps: 25, speed: 0.5, format: gif}\n"),
                              kScene);
  ASSERT_TRUE(s.render.video);
  EXPECT_TRUE(s.render.times.empty());  // no snapshots, a video only
  EXPECT_EQ(s.render.video->fps, 25);
  EXPECT_EQ(s.render.video->speed, 0.5);
  EXPECT_EQ(s.render.video->width, 320);  // render's size unless the video gives its own
  EXPECT_EQ(s.render.video->height, 200);
  EXPECT_EQ(s.render.video->format, VideoFormat::gif);
  // 2 s of trial at half speed and 25 fps: a frame every 0.02 s, both ends included
  const auto t = video_frame_times(s);
  ASSERT_EQ(t.size(), 101u);
  EXPECT_EQ(t.front(), 0.0);
  EXPECT_NEAR(t[37], 0.74, 1e-15);
  EXPECT_NEAR(t.back(), 2.0, 1e-12);
  // read back from the resolved scene
  const Scene r = parse_scene(resolved_yaml(s), kScene);
  ASSERT_TRUE(r.render.video);
  EXPECT_EQ(r.render.video->fps, 25);
  EXPECT_EQ(r.render.video->width, 320);
  EXPECT_EQ(r.render.video->format, VideoFormat::gif);
  EXPECT_TRUE(r.render.times.empty());
  // a clip's span
  Scene c = s;
  c.render.video->from = 0.5;
  c.render.video->to = 0.6;
  EXPECT_EQ(video_frame_times(c).size(), 6u);
  // the trial captures each frame's step once, snapshots shared
  Scene run = small_scene();
  run.render.times = {0.02};
  run.render.video = VideoConfig{};
  run.render.video->fps = 100;  // a frame every 0.01 s of the 0.05 s trial
  const sim::WorldModel m = sim::build_model(run);
  const sim::TrialResult tr = sim::run_trial(m, run.trials[0]);
  ASSERT_EQ(tr.captures.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_NEAR(tr.captures[i].t, 0.01 * double(i), 1e-12);
  EXPECT_TRUE(has(errors(scene_text("render: {width: 320}\n")), "render.times: missing required key 'times' (or 'video')"));
  EXPECT_TRUE(has(errors(scene_text("render: {width: 321, video: {}}\n")),
                  "render.video.width: must be even for mp4 (got 321, from render.width)"));
  EXPECT_TRUE(has(errors(scene_text("render: {video: {speed: 0}}\n")), "render.video.speed: must be >= 0.01"));
}

TEST(SceneRender, CorruptMeshIsASceneError) {
  const auto dir = std::filesystem::temp_directory_path() / ("keyhole_scene_render_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto bad = dir / "bad.obj";
  {
    std::ofstream(bad) << "v 0 0 0\nv 1 0 0\nf 1 2 7\nthis is not an obj file\n";
  }
  const auto e = errors(scene_text("render:\n  times: [0]\n  meshes: {orifice: " + bad.string() + "}\n"));
  std::filesystem::remove_all(dir);
  EXPECT_TRUE(has(e, "error: render.meshes.orifice: cannot load mesh '" + bad.string() + "'"))
      << (e.empty() ? "" : e[0]);
}

}  // namespace
