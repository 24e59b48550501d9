#include "render/video.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

extern char** environ;

namespace keyhole::render {

namespace {

std::string fps_text(double fps) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", fps);
  return buf;
}

std::vector<std::string> ffmpeg_args(const VideoSpec& s) {
  std::vector<std::string> a{"ffmpeg", "-hide_banner", "-nostats", "-loglevel", "error",
                             "-filter_threads", "1",
                             "-f", "rawvideo", "-pix_fmt", "rgb24",
                             "-s", std::to_string(s.width) + "x" + std::to_string(s.height),
                             "-framerate", fps_text(s.fps), "-i", "pipe:0"};
  if (s.palette_pass) {
    a.insert(a.end(), {"-vf", "palettegen=stats_mode=full", "-frames:v", "1", "-update", "1",
                       "-flags", "+bitexact", "-f", "image2", "-c:v", "png", "-y", s.path});
  } else if (s.gif) {
    a.insert(a.end(), {"-i", s.palette, "-lavfi", "[0:v][1:v]paletteuse=dither=bayer:bayer_scale=3",
                       "-loop", "0", "-flags", "+bitexact", "-f", "gif", "-y", s.path});
  } else {
    // yuv420p: what every player reads; bitexact: no encoder version in the file
    a.insert(a.end(), {"-an", "-c:v", "libx264", "-preset", "veryfast", "-crf", "18",
                       "-pix_fmt", "yuv420p", "-threads", "1", "-fflags", "+bitexact",
                       "-flags", "+bitexact", "-map_metadata", "-1", "-f", "mp4", "-y", s.path});
  }
  return a;
}

std::string last_line(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  if (const auto nl = text.find_last_of('\n'); nl != std::string::npos) text.erase(0, nl + 1);
  return text;
}

}  // namespace

VideoEncoder::VideoEncoder(const VideoSpec& spec) : spec_(spec) {
  log_ = spec.path + ".ffmpeg-" + std::to_string(getpid()) + ".log";
  // a socket, not a pipe: send() with MSG_NOSIGNAL reports a stopped ffmpeg as EPIPE
  // instead of raising SIGPIPE in this process
  int sv[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    throw std::runtime_error(std::string("video: socketpair: ") + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, sv[1], 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  const std::vector<std::string> args = ffmpeg_args(spec);
  std::vector<char*> argv;
  for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  const int rc = posix_spawnp(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(sv[1]);
  if (rc != 0) {
    close(sv[0]);
    pid_ = -1;
    std::error_code ec;
    std::filesystem::remove(log_, ec);
    throw std::runtime_error(rc == ENOENT ? "video: ffmpeg not found (install the Debian package ffmpeg)"
                                          : std::string("video: cannot start ffmpeg: ") + std::strerror(rc));
  }
  fd_ = sv[0];
}

VideoEncoder::~VideoEncoder() {
  if (pid_ < 0) return;
  if (fd_ >= 0) close(fd_);
  kill(pid_, SIGKILL);
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  std::error_code ec;
  std::filesystem::remove(spec_.path, ec);
  std::filesystem::remove(log_, ec);
}

void VideoEncoder::fail(const std::string& what) {
  // ffmpeg's own word on it (the child is reaped first), then nothing left behind
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  int status = 0;
  pid_t r = -1;
  if (pid_ >= 0) {
    do {
      r = waitpid(pid_, &status, 0);
    } while (r < 0 && errno == EINTR);
  }
  pid_ = -1;
  const std::string said = last_line(log_);
  std::error_code ec;
  std::filesystem::remove(log_, ec);
  std::filesystem::remove(spec_.path, ec);
  if (r > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 127 && said.empty())
    throw std::runtime_error("video: ffmpeg not found (install the Debian package ffmpeg)");
  std::string why = what;
  auto add = [&](const std::string& x) { why += (why.empty() ? "" : ", ") + x; };
  if (r > 0 && WIFEXITED(status)) add("exit status " + std::to_string(WEXITSTATUS(status)));
  if (r > 0 && WIFSIGNALED(status)) add("killed by signal " + std::to_string(WTERMSIG(status)));
  throw std::runtime_error("video: ffmpeg failed on " + spec_.path + " (" + why +
                           (said.empty() ? "" : ": " + said) + ")");
}

void VideoEncoder::write(const std::vector<std::uint8_t>& rgb) {
  if (rgb.size() != std::size_t(spec_.width) * std::size_t(spec_.height) * 3)
    throw std::runtime_error("video: a frame of the wrong size");
  std::size_t done = 0;
  while (done < rgb.size()) {
    const ssize_t n = send(fd_, rgb.data() + done, rgb.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += std::size_t(n);
    } else if (n < 0 && errno != EINTR) {
      fail(std::string("writing a frame: ") + std::strerror(errno));
    }
  }
}

void VideoEncoder::finish() {
  // end of input: ffmpeg flushes its encoder, closes the file and exits
  shutdown(fd_, SHUT_WR);
  close(fd_);
  fd_ = -1;
  int status = 0;
  pid_t r;
  do {
    r = waitpid(pid_, &status, 0);
  } while (r < 0 && errno == EINTR);
  if (r == pid_ && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    pid_ = -1;
    std::error_code ec;
    std::filesystem::remove(log_, ec);
    return;
  }
  if (r == pid_) {
    // reaped: report it without waiting again
    pid_ = -1;
    const std::string said = last_line(log_);
    std::error_code ec;
    std::filesystem::remove(log_, ec);
    std::filesystem::remove(spec_.path, ec);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127 && said.empty())
      throw std::runtime_error("video: ffmpeg not found (install the Debian package ffmpeg)");
    const std::string why = WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                              : "killed by signal " + std::to_string(WTERMSIG(status));
    throw std::runtime_error("video: ffmpeg failed on " + spec_.path + " (" + why +
                             (said.empty() ? "" : ": " + said) + ")");
  }
  fail(std::string("waitpid: ") + std::strerror(errno));
}

bool ffmpeg_available() {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  char a0[] = "ffmpeg", a1[] = "-version";
  char* argv[] = {a0, a1, nullptr};
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return false;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return false;
  }
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace keyhole::render
