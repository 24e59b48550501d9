// The page's drawing data against the snapshot's frame it is made from: the JSON
// parses, each mesh arrives once with the triangles its file has, the instances'
// poses, the network's nodes and strains and the markers are the frame's.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "io/scene_file.hpp"
#include "orifice/network.hpp"
#include "orifice/orifice.hpp"
#include "plot/scene_frame.hpp"
#include "render/mesh.hpp"
#include "robot/kinematics.hpp"
#include "scene/scene.hpp"
#include "serve/view.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"

namespace {

using namespace keyhole;
using nlohmann::json;

// 6 significant digits: a number within a relative 1e-5 (or 1e-9 absolute, for zeros)
void near6(double got, double want) { EXPECT_NEAR(got, want, 1e-5 * std::abs(want) + 1e-9); }

struct Live {
  std::shared_ptr<const sim::WorldModel> model;
  std::unique_ptr<sim::Trial> trial;
};

// a trial of `scene_file` moved 10 mm in adjust mode for `steps` steps
Live live(const std::string& scene_file, int steps) {
  const Scene s = load_scene(std::string(KEYHOLE_SOURCE_DIR) + "/" + scene_file);
  Live l;
  l.model = sim::make_model(s);
  TrialConfig cfg;
  cfg.name = "view";
  cfg.mode = Mode::locked;
  cfg.controller = s.controller;
  l.trial = std::make_unique<sim::Trial>(l.model, cfg);
  l.trial->unlimited();
  l.trial->set_mode(Mode::adjust);
  l.trial->command(Vec3(0.01, 0, 0));
  for (int i = 0; i < steps; ++i) l.trial->step();
  return l;
}

void check_scene(const sim::Trial& trial, const json& j, const render::Frame& f) {
  ASSERT_EQ(j.at("type"), "scene");
  ASSERT_EQ(j.at("instances").size(), f.meshes.size());
  // the same file drawn twice (the foam jaw's blocks) is sent once
  std::set<std::string> files;
  for (const auto& mi : f.meshes) files.insert(std::filesystem::path(mi.mesh).lexically_normal().string());
  ASSERT_EQ(j.at("meshes").size(), files.size());
  for (std::size_t i = 0; i < f.meshes.size(); ++i) {
    const json& inst = j["instances"][i];
    const json& mesh = j["meshes"][inst.at("mesh").get<std::size_t>()];
    const render::Mesh m = render::load_mesh(f.meshes[i].mesh);
    EXPECT_EQ(mesh.at("indices").size(), 3 * m.triangle_count()) << f.meshes[i].mesh;
    EXPECT_EQ(mesh.at("positions").size(), 3 * m.vertex_count());
    EXPECT_EQ(mesh.at("normals").size(), 3 * m.vertex_count());
    for (std::size_t k = 0; k < m.positions.size(); k += 97) near6(mesh["positions"][k], m.positions[k]);
    EXPECT_EQ(mesh.at("name"), std::filesystem::path(f.meshes[i].mesh).filename().string());
    near6(inst["colour"][0], f.meshes[i].colour.r);
    near6(inst["scale"][2], f.meshes[i].scale.z());
  }
  const render::Camera cam = render::scene_camera(trial.model().scene, f);
  for (int k = 0; k < 3; ++k) near6(j["camera"]["position"][k], cam.position[k]);
  for (int k = 0; k < 3; ++k) near6(j["camera"]["look_at"][k], cam.look_at[k]);
  near6(j["camera"]["fov_deg"], cam.fov_deg);
  ASSERT_EQ(j.at("markers").size(), f.markers.size());
  EXPECT_EQ(j.at("trail").size(), 3 * f.trail.size());
  // the shaft's end from the sixth instance's pose: the physical tip (a physical
  // orifice's T)
  const json& inst = j.at("instrument");
  ASSERT_EQ(inst.at("frame_instance"), 5);
  const Vec3 local(inst["tip_local"][0], inst["tip_local"][1], inst["tip_local"][2]);
  const Vec3 end = f.meshes[5].pose * local;
  EXPECT_LT((end - robot::tip(trial.model().kin, trial.frames())).norm(), 1e-5);
  if (trial.model().orifice.physical()) {
    EXPECT_LT((end - trial.tip()).norm(), 1e-5);
  }
}

void check_view(const sim::Trial& trial, const json& v, const render::Frame& f, const sim::Capture& c) {
  ASSERT_EQ(v.at("poses").size(), 7 * f.meshes.size());
  for (std::size_t i = 0; i < f.meshes.size(); ++i) {
    const Iso3& p = f.meshes[i].pose;
    for (int k = 0; k < 3; ++k) near6(v["poses"][7 * i + k], p.translation()[k]);
    const Eigen::Quaterniond q(v["poses"][7 * i + 6].get<double>(), v["poses"][7 * i + 3].get<double>(),
                               v["poses"][7 * i + 4].get<double>(), v["poses"][7 * i + 5].get<double>());
    // the rotation, not the sign of the quaternion
    EXPECT_LT((q.normalized().toRotationMatrix() - p.linear()).norm(), 1e-5) << i;
  }
  ASSERT_EQ(v.at("markers").size(), 3 * f.markers.size());
  for (std::size_t k = 0; k < f.markers.size(); ++k)
    for (int a = 0; a < 3; ++a) near6(v["markers"][3 * k + a], f.markers[k].p[a]);
  // the tip is the last marker
  for (int a = 0; a < 3; ++a) near6(v["markers"][3 * (f.markers.size() - 1) + a], trial.tip()[a]);
  const std::size_t nl = orifice::wireframe(trial.model().orifice).lines.size();
  ASSERT_EQ(v.at("lines").size(), 6 * (f.lines.size() - nl));
  if (nl > 0) {
    ASSERT_EQ(v.at("nodes").size(), 3 * c.nodes.size());
    for (std::size_t k = 0; k < c.nodes.size(); ++k)
      for (int a = 0; a < 3; ++a) near6(v["nodes"][3 * k + a], c.nodes[k][a]);
    ASSERT_EQ(v.at("strain").size(), nl);
    // the per-mille strains give the frame's colours back
    for (std::size_t k = 0; k < nl; ++k) {
      const render::Rgb want = f.lines[k].colour;
      const render::Rgb got = render::strain_colour(v["strain"][k].get<double>() * 1e-3);
      EXPECT_NEAR(got.r, want.r, 3e-3);
      EXPECT_NEAR(got.g, want.g, 3e-3);
      EXPECT_NEAR(got.b, want.b, 3e-3);
    }
  } else {
    EXPECT_FALSE(v.contains("nodes"));
  }
}

class View : public ::testing::TestWithParam<const char*> {};

TEST_P(View, SceneAndViewAreTheFramesDrawingData) {
  Live l = live(GetParam(), 200);
  const sim::Capture c = l.trial->capture_now();
  const render::Frame f = render::build_frame(*l.model, l.trial->result_so_far(), c);
  const json scene = json::parse(serve::scene_json(*l.model, f, c));
  check_scene(*l.trial, scene, f);
  EXPECT_EQ(json::parse(serve::scene_json(*l.trial)), scene);

  std::string msg = R"({"type":"state",)";
  serve::append_view(*l.model, f, c, msg);
  msg += '}';
  const json state = json::parse(msg);
  check_view(*l.trial, state.at("view"), f, c);
  std::string again = "{";
  serve::append_view(*l.trial, again);
  EXPECT_EQ(json::parse(again + "}"), json::parse("{" + msg.substr(std::string(R"({"type":"state",)").size())));
}

INSTANTIATE_TEST_SUITE_P(Orifices, View,
                         ::testing::Values("scenes/orifices/foam.yaml", "scenes/orifices/fulcrum.yaml",
                                           "scenes/orifices/rectal.yaml", "scenes/examples/minimal.yaml"));

TEST(View, NetworkTopologyIsTheModelsSpringsAndAnchors) {
  Live l = live("scenes/orifices/foam.yaml", 300);
  const sim::Capture c = l.trial->capture_now();
  const render::Frame f = render::build_frame(*l.model, l.trial->result_so_far(), c);
  const json net = json::parse(serve::scene_json(*l.model, f, c)).at("network");
  // the network's own springs and anchors (orifice/network.hpp)
  const orifice::NetworkModel& o = orifice::network_of(l.model->orifice);
  ASSERT_EQ(net.at("nodes"), o.rest.size());
  ASSERT_EQ(net.at("segments").size(), 2 * (o.springs.size() + o.anchors.size()));
  ASSERT_EQ(net.at("fixed").size(), 3 * o.anchors.size());
  // each segment's ends, looked up in the nodes and fixed points, are the frame's line
  std::string v = "{";
  serve::append_view(*l.model, f, c, v);
  const json view = json::parse(v + "}").at("view");
  auto point = [&](std::size_t idx) {
    if (idx < o.rest.size())
      return Vec3(view["nodes"][3 * idx], view["nodes"][3 * idx + 1], view["nodes"][3 * idx + 2]);
    const std::size_t k = idx - o.rest.size();
    return Vec3(net["fixed"][3 * k], net["fixed"][3 * k + 1], net["fixed"][3 * k + 2]);
  };
  for (std::size_t k = 0; k < o.springs.size() + o.anchors.size(); ++k) {
    EXPECT_LT((point(net["segments"][2 * k]) - f.lines[k].a).norm(), 1e-5) << k;
    EXPECT_LT((point(net["segments"][2 * k + 1]) - f.lines[k].b).norm(), 1e-5) << k;
  }
  // the tissue moved: some spring is strained by the probe
  int strained = 0;
  for (const auto& s : view["strain"]) strained += s.get<int>() != 0;
  EXPECT_GT(strained, 0);
}

TEST(View, NonFiniteNumbersAreNull) {
  Live l = live("scenes/examples/minimal.yaml", 1);
  sim::Capture c = l.trial->capture_now();
  render::Frame f = render::build_frame(*l.model, l.trial->result_so_far(), c);
  f.markers.back().p.x() = std::nan("");
  std::string v = "{";
  serve::append_view(*l.model, f, c, v);
  const json view = json::parse(v + "}").at("view");
  EXPECT_TRUE(view["markers"][3 * (f.markers.size() - 1)].is_null());
}

}  // namespace
