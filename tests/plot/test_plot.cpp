// Result plots (SPEC §9): data, scripts and PNGs from synthetic trials, no simulation.
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "plot/plot.hpp"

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
    std::istringstream ls(line);
    std::vector<double> row;
    double v;
    while (ls >> v) row.push_back(v);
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
  s.orifice.jacobian = Vec3(-0.5, 1.0, -0.5).asDiagonal();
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
  EXPECT_NE(gp.find("set output 'tip.png'"), std::string::npos);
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
  spit(fake, "#!/bin/sh\necho \"$2: no luck\" >&2\nexit 3\n");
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

TEST_F(PlotTest, UnwritableFolderThrows) {
  spit(root_ / "a file", "x");
  EXPECT_THROW(plot::write_plots(root_ / "a file" / "out", test_scene(), test_results(),
                                 "/nonexistent/gnuplot"),
               std::runtime_error);
}

}  // namespace
}  // namespace keyhole
