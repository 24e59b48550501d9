// Videos through Debian's ffmpeg: raw RGB frames are piped into an ffmpeg child
// process, which encodes them (H.264 in MP4, or a GIF with its own palette). No
// frame touches the disk; the encoder runs beside the renderer.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace keyhole::render {

struct VideoSpec {
  std::string path;      // the file ffmpeg writes
  int width = 0, height = 0;  // pixels (even for mp4)
  double fps = 30.0;
  bool gif = false;      // else mp4 (H.264, yuv420p)
  // gif only: the palette PNG made by a palette pass (VideoSpec::palette_pass)
  std::string palette;
  // true: this process only computes a 256-colour palette of the frames it is given
  // and writes it to `path` as PNG (the first pass of a GIF)
  bool palette_pass = false;
};

// One ffmpeg child. Its output is bit-exact for the same frames: one encoder
// thread, one filter thread, no version or date in the file.
class VideoEncoder {
 public:
  // Starts ffmpeg; throws std::runtime_error when it cannot be started ("ffmpeg not
  // found ..." when it is not installed).
  explicit VideoEncoder(const VideoSpec& spec);
  ~VideoEncoder();  // an unfinished encoder is stopped and its file removed
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  // One frame: width * height * 3 bytes, RGB8, top row first. Throws when ffmpeg
  // has stopped, with its message.
  void write(const std::vector<std::uint8_t>& rgb);
  // Ends the input and waits for ffmpeg; throws with its message when it failed.
  void finish();

 private:
  void fail(const std::string& what);
  VideoSpec spec_;
  int fd_ = -1;   // our end of ffmpeg's stdin
  pid_t pid_ = -1;
  std::string log_;  // ffmpeg's stderr, a file beside the output
};

// Whether `ffmpeg -version` runs.
bool ffmpeg_available();

}  // namespace keyhole::render
