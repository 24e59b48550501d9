// PNG output for snapshots.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace keyhole::render {

// Writes w x h tightly packed RGB8 pixels (top row first) as an 8-bit RGB PNG.
// compression_level 0..9 (zlib; 1 is fast and still small for renders). Writes
// path + ".tmp-<pid>-<random>" and renames it, so a reader never sees half a file. Throws
// std::runtime_error naming the path on failure.
void write_png(const std::string& path, int w, int h, const std::vector<std::uint8_t>& rgb,
               int compression_level = 1);

// The same PNG in memory (what a notebook displays: Trial._repr_png_). Throws
// std::runtime_error for a bad size or a libpng failure.
std::vector<std::uint8_t> encode_png(int w, int h, const std::vector<std::uint8_t>& rgb, int compression_level = 1);

}  // namespace keyhole::render
