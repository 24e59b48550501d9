// Numbers as text: the shortest form that reads back as the same double
// (std::to_chars: deterministic, exact, locale-free), for every file keyhole writes
// and every message it prints.
#pragma once

#include <string>

namespace keyhole {

std::string shortest(double v);                   // "0.001", "1e+05", "-0", "inf", "nan"
void append_shortest(std::string& out, double v);  // the same, appended

}  // namespace keyhole
