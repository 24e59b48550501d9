// The controllers' table (scene/laws.def): each adjust-mode law as a plain function
// of the measured state, looked up by the scene's controller.type. No registry, no
// static initialisers: the table is a constant array built from the .def lines.
#pragma once

#include <span>

#include "control/controller.hpp"

namespace keyhole::control {

// One control step of adjust mode: the force at W from the measured W, its rate and
// T (the estimate, when the law runs one, has run already). Allocation-free.
using AdjustLaw = Command (*)(const ControllerParams& p, ControllerState& s, const Vec3& W,
                              const Vec3& Wdot, const Vec3& T);

struct Law {
  ControllerType type;
  const char* name;     // controller.type in a scene
  AdjustLaw adjust;     // nullptr: the command comes from outside (see Trial::set_command)
  bool estimates;       // runs the scene's estimator (controller.estimator) online
  const char* caption;  // in the plots' keys
  const char* colour;   // its line and dots in every plot, #rrggbb
};

std::span<const Law> laws();
const Law& law(ControllerType t);

// The built-in laws (control/controller.cpp): eq. 3 with eq. 5's W_d, and eq. 6.
Command wrist_law(const ControllerParams& p, ControllerState& s, const Vec3& W, const Vec3& Wdot,
                  const Vec3& T);
Command tip_law(const ControllerParams& p, ControllerState& s, const Vec3& W, const Vec3& Wdot,
                const Vec3& T);

}  // namespace keyhole::control
