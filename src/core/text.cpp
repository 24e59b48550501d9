#include "core/text.hpp"

#include <charconv>

namespace keyhole {

void append_shortest(std::string& out, double v) {
  char buf[32];  // the longest double, "-2.2250738585072014e-308", is 24
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::string shortest(double v) {
  std::string s;
  append_shortest(s, v);
  return s;
}

}  // namespace keyhole
