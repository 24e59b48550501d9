"""An RLS estimate of the W->T Jacobian written in numpy, feeding keyhole's tip law (foam).

    PYTHONPATH=build/python python3 examples/python/rls_estimator.py [--duration S]

Each step the estimator sees the measured wrist and tip increments dW, dT since the
last update and fits J in dT = J dW by recursive least squares with forgetting
(lambda), one shared covariance P for the three rows. Updates wait for |dW| above a
gate, as the built-in estimators do, so noise-sized moves do not steer the fit. Its J
goes to the scene's own tip law through trial.step(J_hat=...).
"""
import argparse
import pathlib

import numpy as np

import keyhole

ROOT = pathlib.Path(__file__).resolve().parents[2]


class RLS:
    def __init__(self, J0, lam=0.99, p0=1e4, gate=1e-4):
        self.J = np.array(J0, dtype=float)
        self.P = p0 * np.eye(3)
        self.lam, self.gate = lam, gate
        self.W = self.T = None
        self.updates = 0

    def __call__(self, W, T):
        if self.W is None:
            self.W, self.T = W.copy(), T.copy()
            return self.J
        dW, dT = W - self.W, T - self.T
        if np.linalg.norm(dW) < self.gate:
            return self.J
        Pd = self.P @ dW
        k = Pd / (self.lam + dW @ Pd)
        self.J += np.outer(dT - self.J @ dW, k)
        self.P = (self.P - np.outer(k, Pd)) / self.lam
        self.W, self.T = W.copy(), T.copy()
        self.updates += 1
        return self.J


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=25.0, help="s")
    ap.add_argument("--trial", default="tip_x")
    args = ap.parse_args()
    scene = keyhole.load_scene(ROOT / "scenes/orifices/foam.yaml", {"time.duration": args.duration, "render.times": [0]})
    trial = keyhole.Trial(scene, args.trial)
    rls = RLS(trial.state.J_hat)
    while not trial.done:
        s = trial.state
        trial.step(J_hat=rls(s.W_m, s.T_m))
    r = trial.result()
    J_true = trial.probe()["J"]
    print("RLS in numpy on the foam (%s): %s, final error %.4f mm, convergence %s s, %d updates"
          % (args.trial, r.status, r.summary["final_error_mm"], r.summary["convergence_time_s"], rls.updates))
    print("|J_hat - J_probed|_F at the end: %.3f (start %.3f)"
          % (np.linalg.norm(rls.J - J_true), np.linalg.norm(r.samples["J_hat"][0] - J_true)))


if __name__ == "__main__":
    main()
