// MuJoCo as a peer: the same arm as keyhole's Bullet multibody, the default scene's
// robot written as MJCF by robot::export_mjcf (`keyhole export`): the modified DH
// table, the link masses, inertias and COMs, hinge joints with the scene's viscous
// damping, Euler at 1 ms, no contacts. Built
// only where CMake finds Debian's libmujoco-dev (KEYHOLE_BENCH_MUJOCO).
//
// main() first checks the model: the wrist centre W (a site at frame 4's origin) and
// the tip (a site at the instrument's tip) at random joint angles, from MuJoCo's
// kinematics against robot::forward(); they must agree to 1e-9 m.
#include <benchmark/benchmark.h>

#include "bench_common.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <numbers>
#include <random>
#include <string>

#include <mujoco/mujoco.h>

#include "robot/export.hpp"
#include "robot/kinematics.hpp"
#include "scene/scene.hpp"

namespace keyhole::bench {


namespace {

constexpr double kMjDt = 0.001;  // the default scene's time.dt, which the MJCF's timestep is

struct MjDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
  void operator()(mjData* d) const { mj_deleteData(d); }
};

struct MjArm {
  Scene scene = default_scene();
  robot::KinematicModel kin;
  std::unique_ptr<mjModel, MjDeleter> m;
  std::unique_ptr<mjData, MjDeleter> d;
  int site_W = -1, site_T = -1;
  std::string error;
};

// Loads the MJCF from memory through a VFS; error set (and m null) on failure.
std::unique_ptr<MjArm> make_arm() {
  auto arm = std::make_unique<MjArm>();
  arm->kin = robot::make_kinematic_model(arm->scene.robot, arm->scene.instrument);
  const std::string xml = robot::export_mjcf(arm->scene);
  auto vfs = std::make_unique<mjVFS>();  // ~2 MB: not on the stack
  mj_defaultVFS(vfs.get());
  const char* name = "apollo.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
    arm->error = "mj_makeEmptyFileVFS failed";
    return arm;
  }
  const int i = mj_findFileVFS(vfs.get(), name);
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs->filedata[i]));
  char err[1000] = "";
  arm->m.reset(mj_loadXML(name, vfs.get(), err, sizeof err));
  mj_deleteVFS(vfs.get());
  if (!arm->m) {
    arm->error = std::string("mj_loadXML: ") + err;
    return arm;
  }
  arm->d.reset(mj_makeData(arm->m.get()));
  arm->site_W = mj_name2id(arm->m.get(), mjOBJ_SITE, "W");
  arm->site_T = mj_name2id(arm->m.get(), mjOBJ_SITE, "T");
  if (arm->m->nq != 6 || arm->site_W < 0 || arm->site_T < 0) {
    arm->error = "the MJCF model has the wrong joints or sites";
    arm->m.reset();
  }
  return arm;
}

Vec3 site(const MjArm& a, int id) {
  const mjtNum* p = a.d->site_xpos + 3 * id;
  return Vec3(p[0], p[1], p[2]);
}

}  // namespace

bool mujoco_agrees() {
  const auto arm = make_arm();
  if (!arm->m) {
    std::fprintf(stderr, "error: MuJoCo model: %s\n", arm->error.c_str());
    return false;
  }
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  double worst = 0.0;
  for (int n = 0; n < 8; ++n) {
    robot::Joints q;
    for (int k = 0; k < 6; ++k) q[k] = n == 0 ? arm->scene.robot.q0[k] : angle(g);
    for (int k = 0; k < 6; ++k) arm->d->qpos[k] = q[k];
    mj_kinematics(arm->m.get(), arm->d.get());
    const robot::Frames fr = robot::forward(arm->kin, q);
    const double eW = (site(*arm, arm->site_W) - fr.wrist()).norm();
    const double eT = (site(*arm, arm->site_T) - robot::tip(arm->kin, fr)).norm();
    worst = std::max({worst, eW, eT});
    if (!(eW <= 1e-9 && eT <= 1e-9)) {
      std::fprintf(stderr,
                   "error: MuJoCo and robot::forward disagree at sample %d: W by %.3g m, "
                   "T by %.3g m\n",
                   n, eW, eT);
      return false;
    }
  }
  std::fprintf(stderr, "self check: MuJoCo and robot::forward agree on W and T (largest %.2g m)\n",
               worst);
  return true;
}

namespace {

// mj_step of the free arm from q0 at rest, the gravity torque of q0 held constant
// (as BM_bullet_step_free_wrist), restarted every 10 s of simulated time.
void BM_mujoco_step(benchmark::State& state) {
  static const auto arm = make_arm();
  if (!arm->m) {
    fail(state, arm->error);
    return;
  }
  mjModel* m = arm->m.get();
  mjData* d = arm->d.get();
  robot::Joints q0;
  for (int k = 0; k < 6; ++k) q0[k] = arm->scene.robot.q0[k];
  const robot::Joints hold = robot::gravity_torque_full(arm->kin, robot::forward(arm->kin, q0));
  const auto restart = [&] {
    mj_resetData(m, d);
    for (int k = 0; k < 6; ++k) {
      d->qpos[k] = q0[k];
      d->qfrc_applied[k] = hold[k];
    }
  };
  restart();
  constexpr std::int64_t kRestartEvery = 10000;
  std::int64_t k = 0;
  for (auto _ : state) {
    if (++k == kRestartEvery) {
      state.PauseTiming();
      restart();
      k = 0;
      state.ResumeTiming();
    }
    mj_step(m, d);
    benchmark::ClobberMemory();
  }
  for (int j = 0; j < 6; ++j) {
    if (!std::isfinite(d->qpos[j])) fail(state, "MuJoCo's state went non-finite");
  }
  state.counters["rtf"] = benchmark::Counter(kMjDt * static_cast<double>(state.iterations()),
                                             benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_mujoco_step)->UseRealTime();

}  // namespace keyhole::bench
