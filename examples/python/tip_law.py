"""The paper's tip law (eq. 6) written in Python, driving keyhole as an external controller.

    PYTHONPATH=build/python python3 examples/python/tip_law.py [--duration S]

Each control step: eps = J_hat^-1 (T_d - T_m) brings the tip error back to the wrist
centre W, and the PI at W (eq. 3, with the impedance's damping) turns it into a force
f = kp eps + ki int(eps) - kd Wdot, which keyhole adds to gravity compensation. The
run is Fig. 8's: J = diag(-0.5, 1, -0.5), J_hat = diag(-1, 1, -1), a 10 mm move.
"""
import argparse
import pathlib

import numpy as np

import keyhole

ROOT = pathlib.Path(__file__).resolve().parents[2]


def tip_law(gains, integral0):
    kp, ki, kd, dt = gains["kp"], gains["ki"], gains["kd"], gains["dt"]
    integral = np.array(integral0, dtype=float)

    def law(s):
        nonlocal integral
        eps = np.linalg.solve(s.J_hat, s.T_d - s.T_m)
        integral = integral + eps * dt
        return {"f_W": kp * eps + ki * integral - kd * s.Wdot}

    return law


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="s")
    args = ap.parse_args()
    scene = keyhole.load_scene(ROOT / "scenes/paper/fig08.yaml",
                               {"time.duration": args.duration, "trials.1.controller.type": "external"})
    probe = keyhole.Trial(scene, "tip")  # the law's gains and the PI's starting integral
    r = keyhole.run_trial(scene, "tip", controller=tip_law(probe.gains, probe.state.integral))
    s = r.summary
    print("tip law in Python: %s, final error %.4f mm, convergence %s s"
          % (r.status, s["final_error_mm"], s["convergence_time_s"]))
    builtin = keyhole.run(keyhole.load_scene(ROOT / "scenes/paper/fig08.yaml", {"time.duration": args.duration}))
    ref = [t for t in builtin.trials if t.name == "tip"][0]
    gap = np.max(np.linalg.norm(r.samples["T"] - ref.samples["T"], axis=1))
    print("largest gap to the built-in tip law: %.3g m" % gap)


if __name__ == "__main__":
    main()
