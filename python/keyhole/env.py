"""A Gymnasium-style environment over a keyhole trial (gymnasium itself is not needed).

It follows Gymnasium's conventions: ``reset(seed=None, options=None) -> (obs, info)``,
``step(action) -> (obs, reward, terminated, truncated, info)``, ``action_space`` and
``observation_space`` with ``shape``, ``low``, ``high`` and ``dtype``, and ``close()``.
"""

import numpy as np

from . import Trial


class Box:
    """A box in R^n, described as Gymnasium's spaces.Box: shape, bounds and dtype."""

    def __init__(self, low, high, shape, dtype=np.float64):
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def sample(self, rng=None):
        rng = np.random.default_rng() if rng is None else rng
        lo = np.where(np.isfinite(self.low), self.low, -1.0)
        hi = np.where(np.isfinite(self.high), self.high, 1.0)
        return rng.uniform(lo, hi).astype(self.dtype)

    def __repr__(self):
        return "Box(%s, %s, %s, %s)" % (self.low.min(), self.high.max(), self.shape, self.dtype)


class TargetingEnv:
    """Put the instrument tip on the trial's target by a force at the wrist centre W.

    The trial runs with an external controller (whatever the scene says). One ``step``
    holds the action for ``frame_skip`` control periods (``scene.dt`` each).

    * action (3,), N: the force at W on top of gravity compensation and of the force
      that held the arm at rest at t = 0 (so a zero action starts by holding still),
      clipped to +-``max_force``;
    * observation (9,): the measured tip error T_d - T_m (m), the wrist velocity Wdot
      (m/s), and the measured wrist W_m relative to its start (m);
    * reward: minus the true tip error in mm, |T_d - T| * 1e3;
    * terminated: the trial stopped (diverged, joint limit, non-finite state);
      truncated: the scene's duration was reached.
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, scene, trial, frame_skip=10, max_force=20.0, render_mode=None):
        if frame_skip < 1:
            raise ValueError("frame_skip: must be >= 1")
        if not max_force > 0:
            raise ValueError("max_force: must be > 0")
        self.scene = scene
        self.trial_name = trial
        self.frame_skip = int(frame_skip)
        self.max_force = float(max_force)
        self.render_mode = render_mode
        self.action_space = Box(-self.max_force, self.max_force, (3,))
        self.observation_space = Box(-np.inf, np.inf, (9,))
        self._trial = None
        self._f0 = np.zeros(3)
        self._W0 = np.zeros(3)

    def _obs(self, s):
        return np.concatenate([s.T_d - s.T_m, s.Wdot, s.W_m - self._W0])

    def reset(self, seed=None, options=None):
        """Start the trial again (settled, at t = 0); ``seed`` seeds its sensor noise."""
        if self._trial is None:
            self._trial = Trial(self.scene, self.trial_name, controller="external", seed=seed)
        else:
            self._trial.reset(seed=seed)
        s = self._trial.state
        self._W0 = s.W_m
        self._f0 = self._trial.gains["ki"] * s.integral
        return self._obs(s), {"t": s.t, "error_m": float(np.linalg.norm(s.T_d - s.T))}

    def step(self, action):
        if self._trial is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,):
            raise ValueError("action: expected shape (3,), got %s" % (a.shape,))
        if not np.all(np.isfinite(a)):
            raise ValueError("action: not finite")
        a = np.clip(a, -self.max_force, self.max_force)
        self._trial.step(self.frame_skip, f_W=self._f0 + a)
        s = self._trial.state
        err = float(np.linalg.norm(s.T_d - s.T))
        status = self._trial.result().status if s.done else "running"
        terminated = bool(s.done and status == "diverged")
        truncated = bool(s.done and not terminated)
        info = {"t": s.t, "error_m": err, "status": status}
        return self._obs(s), -err * 1e3, terminated, truncated, info

    def render(self):
        if self._trial is None:
            raise RuntimeError("call reset() before render()")
        return self._trial.render(640, 480)

    def close(self):
        self._trial = None
