// From a trial's captured state to what the renderer draws (render/frame.hpp), and
// the snapshots of a run. Above both sim/ and render/, so it lives here, in
// keyhole_core, not in keyhole_render (which stays free of the physics).
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "render/frame.hpp"
#include "render/mesh.hpp"
#include "render/renderer.hpp"
#include "sim/model.hpp"
#include "sim/trial.hpp"

namespace keyhole::render {

// The mesh files a scene draws: the scene's render.meshes, else the built-in ones
// (assets.hpp). orifice is empty when the orifice type has no body to draw.
struct SceneMeshes {
  std::array<std::string, 6> links;
  std::string instrument;
  std::string orifice;
};
SceneMeshes scene_meshes(const Scene& scene);

// Colour of a spring at `strain` ((|d| - rest) / rest): blue compressed, white at
// rest, red stretched, saturating at +-20 %.
Rgb strain_colour(double strain);

// One instant of a trial: link i's mesh at DH frame i of capture.q, the probe at
// frame 6 (its +z along the scene's instrument axis), the orifice's mesh on the
// channel (its +y along orifice.axis), the spring network's springs and anchors
// coloured by strain, the fulcrum A, markers at the target T_d (green), W (blue)
// and the tip T (red), and the tip's trail (the logged T up to capture.t).
Frame build_frame(const sim::WorldModel& model, const sim::TrialResult& result,
                  const sim::Capture& capture);

// The scene's render.camera, or default_camera() fitted to the instrument, the
// orifice and the markers of `frame` (the arm's links left out of the fit). The
// orifice's body meshes (what may hide the target) come through `meshes`: keep one
// for a run's frames.
Camera scene_camera(const Scene& scene, const Frame& frame, MeshCache& meshes);
Camera scene_camera(const Scene& scene, const Frame& frame);

// "adaptive_02.50s.png": the trial's name and the time with 2 decimals, zero-padded
// to the integer digits of `duration` (the scene's time.duration) so that names sort
// in time order.
std::string snapshot_name(const std::string& trial, double t, double duration);

// The scene's render times (in the scene's order) that the trial reached, each with
// its capture.
std::vector<std::pair<double, const sim::Capture*>> snapshot_captures(
    const Scene& scene, const sim::TrialResult& result);

// The trial's video (render.video, its frame times from video_frame_times) into
// `path`: every frame drawn from the trial's captures after the run, seen by one
// camera fitted to the first and the last frame, piped into ffmpeg (a GIF takes a
// palette pass over every 10th frame first). A trial that stopped early ends its
// video there. Returns the frames written (0: the trial reached none, no file).
// Throws std::runtime_error from the renderer or ffmpeg.
std::size_t write_video(Renderer& renderer, const sim::WorldModel& model,
                        const sim::TrialResult& result, const std::string& path);

// videos/<trial>.mp4 (or .gif) of every trial into dir/videos/ (created); returns how
// many were written.
std::size_t write_videos(Renderer& renderer, const sim::WorldModel& model,
                         const std::vector<sim::TrialResult>& results,
                         const std::filesystem::path& dir);

// Renders every snapshot of every trial into dir/snapshots/ (created); returns how
// many were written. Throws std::runtime_error from the renderer or the PNG writer.
std::size_t write_snapshots(Renderer& renderer, const sim::WorldModel& model,
                            const std::vector<sim::TrialResult>& results,
                            const std::filesystem::path& dir);

}  // namespace keyhole::render
