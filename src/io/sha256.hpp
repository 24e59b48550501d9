// SHA-256 of files and text (OpenSSL's libcrypto), as lower-case hex.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace keyhole::io {

std::string sha256_hex(std::string_view data);
// Throws std::runtime_error when the file cannot be read.
std::string sha256_file(const std::filesystem::path& path);

}  // namespace keyhole::io
