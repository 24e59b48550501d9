// The guarded solve is inline (control/linalg.hpp); this unit keeps the header
// compiling on its own.
#include "control/linalg.hpp"
