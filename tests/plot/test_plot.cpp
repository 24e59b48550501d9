// Result plots: data, scripts and PNGs from synthetic trials, no simulation.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "io/outputs.hpp"
#include "plot/plot.hpp"
#include "orifice/orifice.hpp"

namespace keyhole {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

// Data rows of each block of a gnuplot data file (blocks end at two blank lines).
std::vector<std::vector<std::vector<double>>> blocks(const std::string& text) {
  std::vector<std::vector<std::vector<double>>> out(1);
  std::istringstream in(text);
  std::string line;
  int blank = 0;
  while (std::getline(in, line)) {
    if (line.empty()) {
      if (++blank == 2) out.emplace_back();
      continue;
    }
    blank = 0;
    if (line[0] == '#') continue;
    // numbers up to the first word that is not one (the missing-data marker reads as NaN)
    std::istringstream ls(line);
    std::vector<double> row;
    std::string word;
    while (ls >> word) {
      if (word == plot::kMissingValue) {
        row.push_back(std::nan(""));
        continue;
      }
      char* end = nullptr;
      const double v = std::strtod(word.c_str(), &end);
      if (end != word.c_str() + word.size()) break;
      row.push_back(v);
    }
    out.back().push_back(row);
  }
  return out;
}

constexpr int kSamples = 201;  // 0 .. 2 s every 10 ms

// A first-order tip response T = T0 + dT (1 - exp(-t/tc)); J_hat goes from I to J.
sim::TrialResult first_order(const std::string& name, ControllerType c, const Vec3& dT,
                             double tc) {
  const Vec3 T0(0.1, 0.2, -0.3);
  const Mat3 J = Vec3(-0.5, 1.0, -0.5).asDiagonal();
  sim::TrialResult r;
  r.name = name;
  r.controller = c;
  for (int k = 0; k < kSamples; ++k) {
    sim::Sample s;
    s.t = 0.01 * k;
    const double a = 1.0 - std::exp(-s.t / tc);
    s.T = T0 + a * dT;
    s.T_d = T0 + dT;
    s.e = (s.T_d - s.T).norm();
    s.W = s.W_d = Vec3::Zero();
    s.J_hat = c == ControllerType::adaptive ? Mat3(Mat3::Identity() + a * (J - Mat3::Identity()))
                                            : J;
    s.tau = s.F = Vec3::Zero();
    r.log.push_back(s);
  }
  r.end_time = r.log.back().t;
  r.final_J_hat = r.log.back().J_hat;
  return r;
}

Scene test_scene() {
  Scene s = default_scene();
  s.name = "plot's test";  // a quote, to exercise the script's string quoting
  orifice::set(s.orifice, "jacobian", Mat3(Vec3(-0.5, 1.0, -0.5).asDiagonal()));
  TrialConfig a;
  a.name = "slow";
  a.delta_T = Vec3(0.010, 0, 0);
  a.controller.type = ControllerType::tip;
  TrialConfig b;
  b.name = "fast";
  b.delta_T = Vec3(0, -0.005, 0.005);
  b.controller.type = ControllerType::adaptive;
  s.trials = {a, b};
  return s;
}

std::vector<sim::TrialResult> test_results() {
  return {first_order("slow", ControllerType::tip, Vec3(0.010, 0, 0), 0.8),
          first_order("fast", ControllerType::adaptive, Vec3(0, -0.005, 0.005), 0.3)};
}

bool has(const std::vector<std::string>& v, const std::string& s) {
  for (const auto& x : v)
    if (x == s) return true;
  return false;
}

bool mentions(const std::vector<std::string>& v, const std::string& s) {
  for (const auto& x : v)
    if (x.find(s) != std::string::npos) return true;
  return false;
}

std::uint32_t be32(const std::string& b, size_t at) {
  return (std::uint32_t(std::uint8_t(b[at])) << 24) | (std::uint32_t(std::uint8_t(b[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(b[at + 2])) << 8) | std::uint32_t(std::uint8_t(b[at + 3]));
}

// chunk types of a PNG, in order (empty if the signature is wrong)
std::vector<std::string> png_chunks(const std::string& b) {
  static const std::string sig("\x89PNG\r\n\x1a\n", 8);
  std::vector<std::string> out;
  if (b.compare(0, 8, sig) != 0) return out;
  for (size_t at = 8; at + 8 <= b.size();) {
    const std::uint32_t len = be32(b, at);
    out.push_back(b.substr(at + 4, 4));
    at += 12 + size_t(len);
  }
  return out;
}

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // spaces in the path: the plotter must not go through a shell
    root_ = fs::temp_directory_path() /
            ("keyhole plot test " + std::to_string(getpid()) + " " +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(root_);
  }
  fs::path root_;
};

TEST_F(PlotTest, WritesDataAndScripts) {
  const fs::path dir = root_ / "out dir";
  const auto rep = plot::write_plots(dir, test_scene(), test_results());
  for (const char* f : {"plots/tip.dat", "plots/tip.gp", "plots/fast_J_hat.dat",
                        "plots/fast_J_hat.gp"}) {
    EXPECT_TRUE(has(rep.written, f)) << f;
    EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
  }
  // only adaptive trials get a J_hat plot
  EXPECT_FALSE(fs::exists(dir / "plots/slow_J_hat.dat"));
  // nothing left behind but the plots folder
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "plots");
  }
  EXPECT_EQ(entries, 1);

  const auto tip = blocks(slurp(dir / "plots/tip.dat"));
  ASSERT_EQ(tip.size(), 2u);
  for (const auto& b : tip) {
    ASSERT_EQ(b.size(), size_t(kSamples));
    for (const auto& row : b) ASSERT_EQ(row.size(), 6u);
  }
  // slow: along +x, 10 mm (1 - e^-2.5) at t = 2 s
  const double a = 1.0 - std::exp(-2.0 / 0.8);
  EXPECT_DOUBLE_EQ(tip[0].back()[0], 2.0);
  EXPECT_NEAR(tip[0].back()[1], 10.0 * a, 1e-9);
  EXPECT_NEAR(tip[0].back()[2], 10.0 * (1 - a), 1e-9);
  EXPECT_NEAR(tip[0].back()[3], 10.0 * a, 1e-9);
  EXPECT_NEAR(tip[0].front()[1], 0.0, 1e-12);
  EXPECT_NEAR(tip[0].front()[2], 10.0, 1e-9);
  // fast: along (0, -1, 1)/sqrt 2, |dT| = 5 sqrt 2 mm; displacement + error = |dT|
  for (const auto& row : tip[1]) EXPECT_NEAR(row[1] + row[2], 5.0 * std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(tip[1].back()[4], -5.0 * (1 - std::exp(-2.0 / 0.3)), 1e-9);

  const auto jh = blocks(slurp(dir / "plots/fast_J_hat.dat"));
  ASSERT_EQ(jh.size(), 1u);
  ASSERT_EQ(jh[0].size(), size_t(kSamples));
  EXPECT_EQ(jh[0].front(), (std::vector<double>{0, 1, 0, 0, 0, 1, 0, 0, 0, 1}));
  EXPECT_NEAR(jh[0].back()[1], -0.5, 0.01);  // J_xx
  EXPECT_NEAR(jh[0].back()[9], -0.5, 0.01);  // J_zz

  // scripts: the paper's layout, relative data names, nothing absolute
  const std::string gp = slurp(dir / "plots/tip.gp");
  EXPECT_NE(gp.find("set terminal pngcairo size 1000,700 font ',11'"), std::string::npos);
  EXPECT_NE(gp.find("set multiplot layout 2,1"), std::string::npos);
  EXPECT_NE(gp.find("set output 'tip.'.format"), std::string::npos);  // png unless told
  EXPECT_NE(gp.find("'tip.dat' index 1 using 1:3"), std::string::npos);
  EXPECT_NE(gp.find("'slow (tip)'"), std::string::npos);
  EXPECT_NE(gp.find("'fast (adaptive)'"), std::string::npos);
  EXPECT_NE(gp.find("'scene plot''s test'"), std::string::npos);  // quote escaped
  EXPECT_NE(gp.find("target |dT| = 10 mm"), std::string::npos);
  EXPECT_EQ(gp.find("logscale"), std::string::npos);
  EXPECT_EQ(gp.find(root_.string()), std::string::npos);
  const std::string jgp = slurp(dir / "plots/fast_J_hat.gp");
  EXPECT_NE(jgp.find("'fast_J_hat.dat' using 1:2"), std::string::npos);
  EXPECT_NE(jgp.find("'J_xy'"), std::string::npos);
  EXPECT_NE(jgp.find("'J_zz'"), std::string::npos);
}

TEST_F(PlotTest, RendersPngsWhenGnuplotIsThere) {
  if (!plot::gnuplot_available()) GTEST_SKIP() << "gnuplot not on PATH";
  const fs::path dir = root_ / "out dir";
  const auto rep = plot::write_plots(dir, test_scene(), test_results());
  EXPECT_TRUE(rep.warnings.empty()) << rep.warnings.front();
  EXPECT_TRUE(has(rep.written, "plots/tip.png"));
  EXPECT_TRUE(has(rep.written, "plots/fast_J_hat.png"));

  // what a blank page of the same terminal weighs: the plots must be much more
  const fs::path blank_dir = root_ / "blank";
  fs::create_directories(blank_dir);
  spit(blank_dir / "blank.gp",
       "set terminal pngcairo size 1000,700 font ',11'\n"
       "set output 'blank.png'\n"
       "unset border\nunset tics\nunset key\n"
       "plot [0:1][0:1] NaN notitle\n"
       "unset output\n");
  ASSERT_EQ(plot::run_gnuplot("gnuplot", blank_dir, "blank.gp"), "");
  const auto blank = fs::file_size(blank_dir / "blank.png");

  for (const char* f : {"plots/tip.png", "plots/fast_J_hat.png"}) {
    const std::string png = slurp(dir / f);
    const auto chunks = png_chunks(png);
    ASSERT_FALSE(chunks.empty()) << f << ": not a PNG";
    EXPECT_EQ(chunks.front(), "IHDR");
    EXPECT_EQ(chunks.back(), "IEND");
    EXPECT_EQ(be32(png, 16), 1000u) << f;  // width
    EXPECT_EQ(be32(png, 20), 700u) << f;   // height
    for (const auto& c : chunks) EXPECT_NE(c, "tIME") << f << ": a timestamp";
    EXPECT_GT(png.size(), 3 * blank) << f << " (blank page: " << blank << " bytes)";
  }

  // the saved script re-renders the same image from inside plots/
  const std::string first = slurp(dir / "plots/tip.png");
  fs::remove(dir / "plots/tip.png");
  EXPECT_EQ(plot::run_gnuplot("gnuplot", dir / "plots", "tip.gp"), "");
  EXPECT_EQ(slurp(dir / "plots/tip.png"), first);
}

TEST_F(PlotTest, SameInputsGiveByteIdenticalFiles) {
  const auto a = plot::write_plots(root_ / "a", test_scene(), test_results());
  const auto b = plot::write_plots(root_ / "b", test_scene(), test_results());
  ASSERT_EQ(a.written, b.written);
  ASSERT_FALSE(a.written.empty());
  for (const auto& f : a.written) {
    EXPECT_EQ(slurp(root_ / "a" / f), slurp(root_ / "b" / f)) << f;
  }
  // writing again replaces the folder in place
  const auto c = plot::write_plots(root_ / "a", test_scene(), {test_results()[0]});
  EXPECT_FALSE(fs::exists(root_ / "a/plots/fast_J_hat.dat"));
  EXPECT_TRUE(fs::exists(root_ / "a/plots/tip.dat"));
  EXPECT_EQ(blocks(slurp(root_ / "a/plots/tip.dat")).size(), 1u);
}

TEST_F(PlotTest, MissingGnuplotWarnsAndKeepsScripts) {
  const fs::path dir = root_ / "out";
  plot::PlotReport rep;
  ASSERT_NO_THROW(rep = plot::write_plots(dir, test_scene(), test_results(), "/nonexistent/gnuplot"));
  ASSERT_EQ(rep.warnings.size(), 1u);
  EXPECT_EQ(rep.warnings[0],
            "gnuplot not found: wrote plots/*.gp and *.dat; install gnuplot-nox to render them");
  for (const char* f : {"plots/tip.dat", "plots/tip.gp", "plots/fast_J_hat.dat",
                        "plots/fast_J_hat.gp"})
    EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
  EXPECT_FALSE(fs::exists(dir / "plots/tip.png"));
  EXPECT_FALSE(mentions(rep.written, ".png"));

  // a bare name that is not on PATH is just as missing
  rep = plot::write_plots(dir, test_scene(), test_results(), "keyhole-no-such-plotter");
  ASSERT_EQ(rep.warnings.size(), 1u);
  EXPECT_TRUE(mentions(rep.warnings, "gnuplot not found"));
  EXPECT_FALSE(plot::gnuplot_available("/nonexistent/gnuplot"));
}

TEST_F(PlotTest, FailingPlotterWarns) {
  // a plotter that starts, complains and fails on every script
  const fs::path fake = root_ / "fake gnuplot";
  spit(fake, "#!/bin/sh\nfor a; do last=$a; done\necho \"$last: no luck\" >&2\nexit 3\n");
  fs::permissions(fake, fs::perms::owner_all);
  const auto rep = plot::write_plots(root_ / "out", test_scene(), test_results(), fake.string());
  ASSERT_EQ(rep.warnings.size(), 2u);  // tip and fast_J_hat
  EXPECT_TRUE(mentions(rep.warnings, "gnuplot failed on plots/tip.gp"));
  EXPECT_TRUE(mentions(rep.warnings, "exit status 3: tip.gp: no luck"));
  EXPECT_TRUE(mentions(rep.warnings, "fast_J_hat.gp: no luck"));
  EXPECT_TRUE(fs::is_regular_file(root_ / "out/plots/tip.gp"));
  EXPECT_FALSE(fs::exists(root_ / "out/plots/tip.png"));
}

TEST_F(PlotTest, NoTrialsStillRenders) {
  Scene s = test_scene();
  s.trials.clear();
  const auto rep = plot::write_plots(root_ / "out", s, {});
  EXPECT_TRUE(fs::is_regular_file(root_ / "out/plots/tip.gp"));
  if (plot::gnuplot_available()) {
    EXPECT_TRUE(rep.warnings.empty()) << rep.warnings.front();
    EXPECT_TRUE(fs::is_regular_file(root_ / "out/plots/tip.png"));
  }
}

// A physical orifice: the force plot, and the probed J dashed in the J_hat plot.
TEST_F(PlotTest, ForceAndProbedJForAPhysicalOrifice) {
  Scene scene = test_scene();
  scene.orifice.type = OrificeType::foam;
  auto results = test_results();
  const Mat3 Jp = Vec3(-0.43, 1.0, -0.43).asDiagonal();
  for (auto& r : results) {
    r.orifice = OrificeType::foam;
    r.probed = true;
    for (auto& smp : r.log) {
      smp.F = (1.0 - std::exp(-smp.t)) * Vec3(1.0, 2.0, -2.0);  // |F| = 3 (1 - e^-t)
      smp.J_p = Jp;
    }
  }
  const fs::path dir = root_ / "out";
  const auto rep = plot::write_plots(dir, scene, results, "/nonexistent/gnuplot");
  for (const char* f : {"plots/force.dat", "plots/force.gp"}) EXPECT_TRUE(has(rep.written, f)) << f;
  const auto fb = blocks(slurp(dir / "plots/force.dat"));
  ASSERT_EQ(fb.size(), 2u);
  for (const auto& b : fb) {
    ASSERT_EQ(b.size(), size_t(kSamples));
    for (const auto& row : b) {
      ASSERT_EQ(row.size(), 5u);
      const double a = 1.0 - std::exp(-row[0]);
      EXPECT_NEAR(row[1], 3.0 * a, 1e-12);
      EXPECT_NEAR(row[2], a, 1e-12);
      EXPECT_NEAR(row[4], -2.0 * a, 1e-12);
    }
  }
  const std::string fgp = slurp(dir / "plots/force.gp");
  EXPECT_NE(fgp.find("set multiplot layout 2,1"), std::string::npos);
  EXPECT_NE(fgp.find("'force.dat' index 1 using 1:2"), std::string::npos);
  EXPECT_NE(fgp.find("'force.dat' index 0 using 1:5"), std::string::npos);
  EXPECT_NE(fgp.find("title 'F_z'"), std::string::npos);

  // the adaptive trial's J_hat plot: nine more columns, the probed J, drawn dashed
  const auto jb = blocks(slurp(dir / "plots/fast_J_hat.dat"));
  ASSERT_EQ(jb.size(), 1u);
  ASSERT_EQ(jb[0].front().size(), 19u);
  for (int k = 0; k < 9; ++k) EXPECT_EQ(jb[0].back()[10 + k], Jp(k / 3, k % 3)) << k;
  const std::string jgp = slurp(dir / "plots/fast_J_hat.gp");
  EXPECT_NE(jgp.find("using 1:19 with steps dt 2"), std::string::npos);
  EXPECT_NE(jgp.find("'probed J (dashed)'"), std::string::npos);
  EXPECT_EQ(jgp.find("true J"), std::string::npos);  // no plant J for a physical orifice

  // the jacobian plant has no force plot; unprobed trials no probed columns
  scene.orifice.type = OrificeType::jacobian;
  for (auto& r : results) r.probed = false;
  plot::write_plots(dir, scene, results, "/nonexistent/gnuplot");
  EXPECT_FALSE(fs::exists(dir / "plots/force.dat"));
  EXPECT_EQ(blocks(slurp(dir / "plots/fast_J_hat.dat"))[0].front().size(), 10u);
}

// The force-limit hook: a scene type with metrics.force_limit gets the line.
struct WithLimit {
  struct {
    double force_limit = 5.0;
  } metrics;
};
struct WithOptionalLimit {
  struct {
    std::optional<double> force_limit;
  } metrics;
};
template <class S>
constexpr bool kHasForceLimit = requires(const S& s) { s.metrics.force_limit; };

TEST(ForceLimit, ReadWhenTheSceneHasTheKey) {
  EXPECT_EQ(plot::force_limit(WithLimit{}), 5.0);
  WithOptionalLimit o;
  EXPECT_FALSE(plot::force_limit(o));
  o.metrics.force_limit = 3.5;
  EXPECT_EQ(plot::force_limit(o), 3.5);
  WithLimit off;
  off.metrics.force_limit = 0.0;  // 0: no limit
  EXPECT_FALSE(plot::force_limit(off));
  // today's Scene has no such key unless the tissue-safety key is merged
  EXPECT_EQ(plot::force_limit(default_scene()).has_value(), kHasForceLimit<Scene>);
}

// A campaign as the generator makes it: 2 controllers x 3 trials, 10 mm moves,
// first-order responses; adaptive_02 never converges (reported, not drawn as a time).
Scene campaign_scene() {
  Scene s = default_scene();
  s.name = "campaign";
  s.seed = 7;
  s.duration = 2.0;
  s.campaign.enabled = true;
  s.campaign.trials_per_controller = 3;
  s.campaign.controllers = {ControllerType::tip, ControllerType::adaptive};
  s.campaign.distance = 0.010;
  expand_campaign(s);
  return s;
}

struct CampaignCase {
  const char* name;
  ControllerType c;
  double tc;  // s
};
constexpr CampaignCase kCampaign[] = {
    {"tip_00", ControllerType::tip, 0.20},      {"tip_01", ControllerType::tip, 0.25},
    {"tip_02", ControllerType::tip, 0.30},      {"adaptive_00", ControllerType::adaptive, 0.10},
    {"adaptive_01", ControllerType::adaptive, 0.12}, {"adaptive_02", ControllerType::adaptive, 5.0}};

std::vector<sim::TrialResult> campaign_results(const Scene& s) {
  std::vector<sim::TrialResult> out;
  const double tol = s.metrics.tolerance;
  for (const auto& k : kCampaign) {
    const TrialConfig* cfg = nullptr;
    for (const auto& t : s.trials)
      if (t.name == k.name) cfg = &t;
    EXPECT_NE(cfg, nullptr) << k.name << ": not a name the generator makes";
    const Vec3 dT = cfg ? cfg->delta_T : Vec3(0.01, 0, 0);
    sim::TrialResult r = first_order(k.name, k.c, dT, k.tc);
    if (cfg) r.campaign = cfg->campaign;
    // e = |dT| e^(-t/tc) <= tol from tc ln(|dT|/tol) on
    const double tconv = k.tc * std::log(dT.norm() / tol);
    if (tconv <= r.end_time) {
      r.status = sim::Status::converged;
      r.metrics.convergence_time = tconv;
    } else {
      r.status = sim::Status::not_converged;
    }
    out.push_back(r);
  }
  return out;
}

TEST_F(PlotTest, CampaignPlots) {
  const Scene scene = campaign_scene();
  ASSERT_EQ(scene.trials.size(), 6u);
  const auto results = campaign_results(scene);
  const fs::path dir = root_ / "out";
  const auto rep = plot::write_plots(dir, scene, results, "/nonexistent/gnuplot");
  for (const char* f : {"plots/campaign_displacement.dat", "plots/campaign_displacement.gp",
                        "plots/campaign_convergence.dat", "plots/campaign_convergence.gp",
                        "plots/campaign_error.gp", "plots/tip.gp"})
    EXPECT_TRUE(has(rep.written, f)) << f;

  // displacement: one block per trial, tip's then adaptive's, |T - T0| in mm
  const auto disp = blocks(slurp(dir / "plots/campaign_displacement.dat"));
  ASSERT_EQ(disp.size(), 6u);
  for (size_t b = 0; b < 6; ++b) {
    ASSERT_EQ(disp[b].size(), size_t(kSamples)) << b;
    const double tc = kCampaign[b].tc;
    for (size_t i = 0; i < disp[b].size(); i += 50) {
      const auto& row = disp[b][i];
      ASSERT_EQ(row.size(), 3u);
      EXPECT_NEAR(row[1], 10.0 * (1 - std::exp(-row[0] / tc)), 1e-9) << b << " " << i;
      EXPECT_NEAR(row[1] + row[2], 10.0, 1e-9);
    }
  }
  const std::string dgp = slurp(dir / "plots/campaign_displacement.gp");
  EXPECT_NE(dgp.find("set multiplot layout 2,1"), std::string::npos);
  EXPECT_NE(dgp.find("'tip (fixed J_hat), 3 trials, 3 converged'"), std::string::npos);
  EXPECT_NE(dgp.find("'adaptive (Broyden), 3 trials, 2 converged'"), std::string::npos);
  EXPECT_NE(dgp.find("'campaign_displacement.dat' index 0:2 using 1:2"), std::string::npos);
  EXPECT_NE(dgp.find("'campaign_displacement.dat' index 3:5 using 1:2"), std::string::npos);
  EXPECT_NE(dgp.find("target 10 mm"), std::string::npos);
  EXPECT_NE(dgp.find("(9.5):(10.5) with filledcurves"), std::string::npos);  // tolerance band
  EXPECT_EQ(dgp.find("tip_00"), std::string::npos);  // no per-trial legend
  // error curves per controller: the same blocks, their error column, log scale
  const std::string egp = slurp(dir / "plots/campaign_error.gp");
  EXPECT_NE(egp.find("set multiplot layout 2,1"), std::string::npos);
  EXPECT_NE(egp.find("set logscale y"), std::string::npos);
  EXPECT_NE(egp.find("'campaign_displacement.dat' index 0:2 using 1:($3 > 0 ? $3 : NaN)"), std::string::npos);
  EXPECT_NE(egp.find("'campaign_displacement.dat' index 3:5 using 1:($3 > 0 ? $3 : NaN)"), std::string::npos);
  EXPECT_NE(egp.find("'adaptive (Broyden), 3 trials, 2 converged'"), std::string::npos);
  EXPECT_NE(egp.find("0.5 with lines dt 2"), std::string::npos);  // the tolerance, mm

  // convergence: a block per controller, a row per trial with its time
  const auto conv = blocks(slurp(dir / "plots/campaign_convergence.dat"));
  ASSERT_EQ(conv.size(), 2u);
  ASSERT_EQ(conv[0].size(), 3u);
  ASSERT_EQ(conv[1].size(), 3u);
  const double ln = std::log(0.010 / 5e-4);
  for (size_t k = 0; k < 2; ++k) {
    for (size_t i = 0; i < 3; ++i) {
      const auto& row = conv[k][i];
      ASSERT_EQ(row.size(), 5u);
      EXPECT_EQ(row[0], double(i));
      EXPECT_GT(row[1], k + 1 - 0.5);  // inside its column
      EXPECT_LT(row[1], k + 1 + 0.5);
      if (i > 0) {
        EXPECT_GT(row[1], conv[k][i - 1][1]);
      }
      const bool ok = !(k == 1 && i == 2);
      EXPECT_EQ(row[3], ok ? 1.0 : 0.0);
      if (ok) {
        EXPECT_NEAR(row[2], kCampaign[3 * k + i].tc * ln, 1e-12);
        EXPECT_TRUE(std::isnan(row[4]));
      } else {
        EXPECT_TRUE(std::isnan(row[2]));
        EXPECT_GT(row[4], 0.30 * ln);  // above every converged time
      }
    }
  }
  const std::string cdat = slurp(dir / "plots/campaign_convergence.dat");
  EXPECT_NE(cdat.find("adaptive_02 not_converged"), std::string::npos);
  // medians: tip 0.25 ln 20 = 0.749 s; adaptive's middle trial 0.12 ln 20 = 0.359 s
  // (the one that never converged counts as slowest); ratio 2.08
  const std::string cgp = slurp(dir / "plots/campaign_convergence.gp");
  EXPECT_NE(cgp.find("'tip: median 0.749 s, 3/3 converged'"), std::string::npos);
  EXPECT_NE(cgp.find("'adaptive: median 0.359 s, 2/3 converged'"), std::string::npos);
  EXPECT_NE(cgp.find("'adaptive: 1 did not converge'"), std::string::npos);
  EXPECT_NE(cgp.find("median tip/adaptive = 2.08 (95% CI "), std::string::npos);
  // the same numbers as the summary's campaign block (one statistics module)
  const auto sj = nlohmann::json::parse(io::summary_json(scene, results)).at("campaign");
  EXPECT_NEAR(sj.at("controllers").at("tip").at("median_convergence_time_s").get<double>(), 0.25 * ln, 1e-12);
  EXPECT_NEAR(sj.at("controllers").at("adaptive").at("median_convergence_time_s").get<double>(), 0.12 * ln, 1e-12);
  EXPECT_EQ(sj.at("controllers").at("adaptive").at("censored"), 1);
  const double ratio = sj.at("median_ratio").get<double>();
  EXPECT_NEAR(ratio, 0.25 / 0.12, 1e-12);
  const auto& ci = sj.at("median_ratio_ci");
  auto two = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", std::round(v * 100) / 100);
    return std::string(b);
  };
  // a one-sided interval reads as the bound it is, as the summary's kind says
  const std::string kind = sj.at("median_ratio_ci_kind").get<std::string>();
  const std::string range = kind == "two_sided"          ? two(ci[0].get<double>()) + " - " + two(ci[1].get<double>())
                            : kind == "lower_bound_only" ? ">= " + two(ci[0].get<double>())
                            : kind == "upper_bound_only" ? "<= " + two(ci[1].get<double>())
                                                         : std::string("undetermined");
  EXPECT_NE(cgp.find("(95% CI " + range + ")"), std::string::npos) << cgp;
  EXPECT_NE(cgp.find("set arrow 1 from "), std::string::npos);  // the median bars
  EXPECT_NE(cgp.find("set arrow 2 from "), std::string::npos);
  EXPECT_EQ(cgp.find("tip: 0 did not"), std::string::npos);

  // tip.gp: one key entry per controller, none per trial
  const std::string tgp = slurp(dir / "plots/tip.gp");
  EXPECT_EQ(tgp.find("tip_00"), std::string::npos);
  EXPECT_NE(tgp.find("'tip (3 trials)'"), std::string::npos);
  EXPECT_NE(tgp.find("'adaptive (3 trials)'"), std::string::npos);

  // without a campaign there are no campaign plots
  Scene off = scene;
  off.campaign.enabled = false;
  plot::write_plots(dir, off, results, "/nonexistent/gnuplot");
  EXPECT_FALSE(fs::exists(dir / "plots/campaign_convergence.dat"));
  EXPECT_NE(slurp(dir / "plots/tip.gp").find("'tip_00 (tip)'"), std::string::npos);
}

// A campaign with a trial that did not converge and one whose state went non-finite:
// no .dat holds "nan" or "inf" (gnuplot's missing-data marker instead), and every
// script renders exactly as it did with the "NaN" marker it replaced.
TEST_F(PlotTest, CampaignDataHoldsOnlyFiniteNumbers) {
  const Scene scene = campaign_scene();
  auto results = campaign_results(scene);
  sim::TrialResult& bad = results[1];  // tip_01: its last samples blow up
  bad.status = sim::Status::diverged;
  bad.metrics.convergence_time.reset();
  for (std::size_t k = bad.log.size() - 20; k < bad.log.size(); ++k) {
    sim::Sample& s = bad.log[k];
    s.T.x() = std::numeric_limits<double>::infinity();
    s.e = std::nan("");
  }
  // and the estimate of adaptive_02 (its J_hat plot)
  for (std::size_t k = results[5].log.size() - 20; k < results[5].log.size(); ++k)
    results[5].log[k].J_hat(0, 0) = -std::numeric_limits<double>::infinity();
  const bool render = plot::gnuplot_available();
  const fs::path dir = root_ / "out";
  const auto rep = plot::write_plots(dir, scene, results, render ? "gnuplot" : "/nonexistent/gnuplot");
  if (render) {
    EXPECT_TRUE(rep.warnings.empty()) << rep.warnings.front();
  }
  int dats = 0, missing = 0;
  for (const auto& e : fs::directory_iterator(dir / "plots")) {
    if (e.path().extension() != ".dat") continue;
    ++dats;
    std::istringstream in(slurp(e.path()));
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      std::string word;
      while (ls >> word) {
        missing += word == plot::kMissingValue;
        char* end = nullptr;
        const double v = std::strtod(word.c_str(), &end);
        EXPECT_FALSE(end == word.c_str() + word.size() && !std::isfinite(v))
            << e.path().filename() << ":" << n << ": " << line;
      }
    }
  }
  EXPECT_GE(dats, 6);      // tip, campaign_displacement, campaign_convergence, 3 J_hat
  EXPECT_GE(missing, 20 * 2 * 2 + 20 + 6);  // tip_01 in tip.dat and campaign_displacement.dat,
                                            // adaptive_02's J_hat, each trial's time or y_nc
  const std::string conv = slurp(dir / "plots/campaign_convergence.dat");
  EXPECT_NE(conv.find(std::string(" ") + plot::kMissingValue + " 0 "), std::string::npos);  // no time
  EXPECT_NE(conv.find(std::string(" 1 ") + plot::kMissingValue + " "), std::string::npos);  // no y_nc
  EXPECT_NE(slurp(dir / "plots/tip.gp").find("set datafile missing '?'\n"), std::string::npos);
  if (!render) GTEST_SKIP() << "gnuplot not on PATH: the scripts were not rendered";

  // the same images as the "NaN" marker drew: the old files, rebuilt from the new
  const fs::path old = root_ / "old";
  fs::copy(dir / "plots", old);
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(old)) {
    std::string text = slurp(e.path());
    if (e.path().extension() == ".dat") {
      std::string back;
      std::istringstream in(text);
      std::string line;
      while (std::getline(in, line)) {
        if (!line.empty() && line[0] != '#') {
          std::string row, word;
          std::istringstream ls(line);
          while (ls >> word) row += (row.empty() ? "" : " ") + (word == plot::kMissingValue ? "NaN" : word);
          line = row;
        }
        back += line + "\n";
      }
      spit(e.path(), back);
    } else if (e.path().extension() == ".gp") {
      const std::string marker = "set datafile missing '?'\n";
      ASSERT_NE(text.find(marker), std::string::npos) << e.path();
      text.replace(text.find(marker), marker.size(), "set datafile missing 'NaN'\n");
      spit(e.path(), text);
    }
  }
  for (const auto& e : fs::directory_iterator(old)) {
    if (e.path().extension() != ".gp") continue;
    const std::string stem = e.path().stem().string();
    ASSERT_EQ(plot::run_gnuplot("gnuplot", old, stem + ".gp"), "") << stem;
    EXPECT_EQ(slurp(old / (stem + ".png")), slurp(dir / "plots" / (stem + ".png"))) << stem;
    ++pngs;
  }
  EXPECT_GE(pngs, 5);
}

TEST_F(PlotTest, CampaignPngsRenderAndRepeat) {
  if (!plot::gnuplot_available()) GTEST_SKIP() << "gnuplot not on PATH";
  const Scene scene = campaign_scene();
  const auto results = campaign_results(scene);
  const auto a = plot::write_plots(root_ / "a", scene, results);
  const auto b = plot::write_plots(root_ / "b", scene, results);
  EXPECT_TRUE(a.warnings.empty()) << a.warnings.front();
  ASSERT_EQ(a.written, b.written);
  for (const auto& f : a.written) EXPECT_EQ(slurp(root_ / "a" / f), slurp(root_ / "b" / f)) << f;

  const fs::path blank_dir = root_ / "blank";
  fs::create_directories(blank_dir);
  spit(blank_dir / "blank.gp",
       "set terminal pngcairo size 1000,700 font ',11'\n"
       "set output 'blank.png'\n"
       "unset border\nunset tics\nunset key\n"
       "plot [0:1][0:1] NaN notitle\n"
       "unset output\n");
  ASSERT_EQ(plot::run_gnuplot("gnuplot", blank_dir, "blank.gp"), "");
  const auto blank = fs::file_size(blank_dir / "blank.png");
  for (const char* f : {"plots/campaign_displacement.png", "plots/campaign_error.png",
                        "plots/campaign_convergence.png"}) {
    EXPECT_TRUE(has(a.written, f)) << f;
    const std::string png = slurp(root_ / "a" / f);
    const auto chunks = png_chunks(png);
    ASSERT_FALSE(chunks.empty()) << f << ": not a PNG";
    EXPECT_EQ(chunks.front(), "IHDR");
    EXPECT_EQ(chunks.back(), "IEND");
    EXPECT_EQ(be32(png, 16), 1000u) << f;
    EXPECT_EQ(be32(png, 20), 700u) << f;
    for (const auto& c : chunks) EXPECT_NE(c, "tIME") << f << ": a timestamp";
    EXPECT_GT(png.size(), 3 * blank) << f << " (blank page: " << blank << " bytes)";
  }
}

// plots.formats: one script, every format asked for, each what it says it is, the
// same bytes on a second run (the PDF's date stamp included)
TEST_F(PlotTest, EveryFormatFromTheSameScript) {
  if (!plot::gnuplot_available()) GTEST_SKIP() << "gnuplot not on PATH";
  Scene s = test_scene();
  s.plots.formats = {"svg", "pdf", "png"};
  const auto a = plot::write_plots(root_ / "a", s, test_results());
  EXPECT_TRUE(a.warnings.empty()) << a.warnings.front();
  for (const char* stem : {"plots/tip", "plots/fast_J_hat"}) {
    const std::string st(stem);
    for (const char* ext : {".gp", ".png", ".pdf", ".svg"}) EXPECT_TRUE(has(a.written, st + ext)) << st + ext;
    EXPECT_EQ(slurp(root_ / "a" / (st + ".png")).substr(1, 3), "PNG");
    const std::string pdf = slurp(root_ / "a" / (st + ".pdf"));
    EXPECT_EQ(pdf.substr(0, 5), "%PDF-");
    EXPECT_NE(pdf.find("/CreationDate (D:19700101000000"), std::string::npos);
    const std::string svg = slurp(root_ / "a" / (st + ".svg"));
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("width=\"1000\""), std::string::npos);
  }
  // the saved script draws any of them again, from inside plots/
  const std::string svg = slurp(root_ / "a/plots/tip.svg");
  fs::remove(root_ / "a/plots/tip.svg");
  ASSERT_EQ(plot::run_gnuplot("gnuplot", root_ / "a/plots", "tip.gp", "svg"), "");
  EXPECT_EQ(slurp(root_ / "a/plots/tip.svg"), svg);
  const auto b = plot::write_plots(root_ / "b", s, test_results());
  ASSERT_EQ(a.written, b.written);
  for (const auto& f : a.written) EXPECT_EQ(slurp(root_ / "a" / f), slurp(root_ / "b" / f)) << f;
  // png only by default
  const auto c = plot::write_plots(root_ / "c", test_scene(), test_results());
  EXPECT_FALSE(mentions(c.written, ".pdf"));
  EXPECT_FALSE(mentions(c.written, ".svg"));
}

// A trial that logged nothing cannot be drawn; it is named on each plot and in a
// warning, and every other trial is drawn.
TEST_F(PlotTest, NoTrialIsDroppedSilently) {
  Scene s = test_scene();
  s.orifice.type = OrificeType::fulcrum;  // force.png too
  TrialConfig c = s.trials[0];
  c.name = "stillborn";
  s.trials.push_back(c);
  auto results = test_results();
  sim::TrialResult dead = results[0];
  dead.name = "stillborn";
  dead.log.clear();
  results.insert(results.begin() + 1, dead);
  const auto rep = plot::write_plots(root_ / "out", s, results, "/nonexistent/gnuplot");
  EXPECT_TRUE(mentions(rep.warnings, "no samples logged for trial 'stillborn': not drawn")) << rep.warnings.front();
  for (const char* f : {"plots/tip", "plots/force"}) {
    const std::string gp = slurp(root_ / "out" / (std::string(f) + ".gp"));
    EXPECT_NE(gp.find("not drawn (no samples): stillborn"), std::string::npos) << f;
    // the two others, in their blocks
    EXPECT_EQ(blocks(slurp(root_ / "out" / (std::string(f) + ".dat"))).size(), 2u) << f;
    EXPECT_NE(gp.find("index 1 using"), std::string::npos) << f;
    EXPECT_EQ(gp.find("index 2 using"), std::string::npos) << f;
  }
  // all drawn: no label
  results.erase(results.begin() + 1);
  s.trials.pop_back();
  const auto ok = plot::write_plots(root_ / "ok", s, results, "/nonexistent/gnuplot");
  EXPECT_EQ(slurp(root_ / "ok/plots/tip.gp").find("not drawn"), std::string::npos);
  EXPECT_FALSE(mentions(ok.warnings, "no samples"));
}

TEST_F(PlotTest, UnwritableFolderThrows) {
  spit(root_ / "a file", "x");
  EXPECT_THROW(plot::write_plots(root_ / "a file" / "out", test_scene(), test_results(),
                                 "/nonexistent/gnuplot"),
               std::runtime_error);
}

}  // namespace
}  // namespace keyhole
