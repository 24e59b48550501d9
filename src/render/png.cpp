#include "render/png.hpp"

#include <algorithm>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <system_error>

#include <png.h>
#include <unistd.h>

namespace keyhole::render {

namespace {

// libpng reports errors by longjmp: this function holds no C++ objects with
// destructors across the setjmp, and returns libpng's message (empty on success).
struct PngErr {
  char msg[256] = "";
};

void on_error(png_structp png, png_const_charp msg) {
  auto* e = static_cast<PngErr*>(png_get_error_ptr(png));
  std::snprintf(e->msg, sizeof e->msg, "%s", msg ? msg : "libpng error");
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}

bool encode(std::FILE* fp, int w, int h, const std::uint8_t* rgb, int level, PngErr* err) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, err, on_error, on_warning);
  if (!png) {
    std::snprintf(err->msg, sizeof err->msg, "png_create_write_struct failed");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(err->msg, sizeof err->msg, "png_create_info_struct failed");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, fp);
  png_set_compression_level(png, level);
  // renders are smooth: the "up"/"sub" filters beat none at a fast level, and a
  // fixed filter keeps the bytes independent of libpng's heuristics
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_IHDR(png, info, png_uint_32(w), png_uint_32(h), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < h; ++y)
    png_write_row(png, const_cast<png_bytep>(rgb + std::size_t(y) * std::size_t(w) * 3));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

std::vector<std::uint8_t> encode_png(int w, int h, const std::vector<std::uint8_t>& rgb, int compression_level) {
  if (w <= 0 || h <= 0 || rgb.size() != std::size_t(w) * std::size_t(h) * 3)
    throw std::runtime_error("png: bad size " + std::to_string(w) + "x" + std::to_string(h) + " for " +
                             std::to_string(rgb.size()) + " bytes");
  // the encoder writes to a stdio stream: one over a growing buffer
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* fp = open_memstream(&buf, &len);
  if (!fp) throw std::runtime_error(std::string("png: open_memstream: ") + std::strerror(errno));
  PngErr err;
  const bool ok = encode(fp, w, h, rgb.data(), std::clamp(compression_level, 0, 9), &err);
  const bool closed = std::fclose(fp) == 0;  // sets buf, len
  std::vector<std::uint8_t> out;
  if (ok && closed) out.assign(reinterpret_cast<std::uint8_t*>(buf), reinterpret_cast<std::uint8_t*>(buf) + len);
  std::free(buf);
  if (!ok) throw std::runtime_error(std::string("png: libpng: ") + err.msg);
  if (!closed) throw std::runtime_error("png: writing to memory failed");
  return out;
}

void write_png(const std::string& path, int w, int h, const std::vector<std::uint8_t>& rgb,
               int compression_level) {
  auto fail = [&](const std::string& why) {
    return std::runtime_error("png '" + path + "': " + why);
  };
  if (w <= 0 || h <= 0) throw fail("bad size " + std::to_string(w) + "x" + std::to_string(h));
  if (rgb.size() != std::size_t(w) * std::size_t(h) * 3)
    throw fail("pixel buffer has " + std::to_string(rgb.size()) + " bytes, expected " +
               std::to_string(std::size_t(w) * std::size_t(h) * 3));
  const int level = std::clamp(compression_level, 0, 9);

  // unique to the process: two writers of one path never share a temporary
  const std::string tmp = path + ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(std::random_device{}());
  std::FILE* fp = std::fopen(tmp.c_str(), "wb");
  if (!fp) throw fail("cannot open '" + tmp + "' for writing: " + std::strerror(errno));
  PngErr err;
  const bool ok = encode(fp, w, h, rgb.data(), level, &err);
  const bool flushed = std::fflush(fp) == 0;
  const int saved = errno;
  const bool closed = std::fclose(fp) == 0;
  if (!ok || !flushed || !closed) {
    std::remove(tmp.c_str());
    throw fail(!ok ? std::string("libpng: ") + err.msg
                   : std::string("write failed: ") + std::strerror(saved));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw fail("cannot rename '" + tmp + "': " + ec.message());
  }
}

}  // namespace keyhole::render
