// The paper's three tip controllers (eqs. 3, 5, 6; the estimators are in estimator.hpp)
// as plain functions of measurements and explicit state: fixed-size Eigen, no heap,
// no Bullet. The same code runs in the simulator, the tests and the benchmarks.
//
// Every law ends in the low-level PI at W (eq. 3): it produces a W-space error
// eps_W and the PI turns it into an equivalent force f at W; the robot maps f to
// motor torques with J_r^T and adds gravity compensation.
#pragma once

#include <cstdint>

#include "control/estimator.hpp"
#include "control/linalg.hpp"
#include "scene/scene.hpp"

namespace keyhole::control {

struct ControllerParams {
  ControllerType type = ControllerType::tip;
  double kp = 0.0;  // N/m
  double ki = 0.0;  // N/(m s)
  double kd = 0.0;  // N s/m, damping of the impedance at W (see pi_at_wrist)
  double dt = 1e-3; // s, control period
  EstimatorParams estimator;  // the adaptive law's (eq. 14's gate and eq. 12's alpha included)
};

// The parameters of a scene's controller at control period dt (s).
ControllerParams make_params(const ControllerConfig& c, double dt);

struct ControllerState {
  Vec3 integral = Vec3::Zero();  // m s, the PI's integral of eps_W
  Vec3 W_d = Vec3::Zero();       // m, wrist target (wrist law, locked mode)
  Vec3 T_d = Vec3::Zero();       // m, tip target
  Vec3 T_d_dot = Vec3::Zero();   // m/s, the target's velocity, fed forward (tip laws)
  EstimatorState est;            // J_hat lives here for every law
};

struct Command {
  Vec3 f = Vec3::Zero();      // N, equivalent force at W
  Vec3 eps_W = Vec3::Zero();  // m, error the PI acted on
  SolveKind solve = SolveKind::exact;
};

// Sets up a trial's state: J_hat0, targets from W0, T0 and dT (eq. 5 for the wrist
// law, through the guarded solve), and the integral that holds the arm at rest.
ControllerState init_controller(const ControllerParams& p, const Mat3& J_hat0, const Vec3& W0,
                                const Vec3& T0, const Vec3& delta_T, const Vec3& integral0);

// PI at W (eq. 3) on a given W-space error, with the impedance's damping on the
// measured wrist velocity Wdot (m/s): f = kp eps + ki int(eps) - kd Wdot. Eq. 3 as
// printed has no damping term, but a PI on a mass needs damping to be stable (the
// s^2 term of m s^3 + c s^2 + kp s + ki); kd = 0 leaves only the arm's joint friction.
Command pi_at_wrist(const ControllerParams& p, ControllerState& s, const Vec3& eps_W,
                    const Vec3& Wdot);

// Anti-windup by clamping (conditional integration): undoes this step's integration
// of c.eps_W while a drive saturates, so the integral holds what the arm could act
// on. Clamping needs no tuning constant; back-calculation would need the saturated
// joint torques mapped back to W through J_r^-T, singular where the arm is.
void hold_integral(const ControllerParams& p, ControllerState& s, const Command& c);

// Locked mode: hold W_d.
Command control_locked(const ControllerParams& p, ControllerState& s, const Vec3& W,
                       const Vec3& Wdot);

// Adjust mode with the trial's law, from the table of scene/laws.def: wrist (eq. 3
// with eq. 5), tip and adaptive (eq. 6; the adaptive estimate must have run first, see
// estimate()). An external controller's law is outside: this returns no force.
Command control_adjust(const ControllerParams& p, ControllerState& s, const Vec3& W,
                       const Vec3& Wdot, const Vec3& T);

}  // namespace keyhole::control
