"""A Gymnasium environment over a keyhole trial, without depending on gymnasium.

``TargetingEnv`` keeps Gymnasium's documented API (``gymnasium.Env`` and
``gymnasium.spaces.Box``): ``reset(*, seed=None, options=None) -> (obs, info)``, where a
seed reseeds ``np_random`` (and the trial's sensor noise); ``step(action) -> (obs,
reward, terminated, truncated, info)``; ``render()`` by ``render_mode`` (``None`` or
``"rgb_array"``, listed in ``metadata["render_modes"]`` with ``render_fps``);
``close()``; ``spec`` (an :class:`EnvSpec`: ``id``, ``entry_point``,
``max_episode_steps``, ``kwargs``...); ``unwrapped``; use as a context manager. Its
spaces are :class:`Box`: ``shape``, ``dtype``, ``low``, ``high``, ``sample()``,
``contains()`` (and ``in``), ``seed()``, ``np_random``. tests/python/test_env.py checks
each rule.
"""

import dataclasses
import math
import warnings

import numpy as np

from . import Trial


class Box:
    """A box in R^n, as Gymnasium's spaces.Box: shape, bounds, dtype, its own generator."""

    def __init__(self, low, high, shape, dtype=np.float64, seed=None):
        self.shape = tuple(int(n) for n in shape)
        self.dtype = np.dtype(dtype)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
        if np.any(self.low > self.high):
            raise ValueError("Box: low > high")
        self._np_random = None
        if seed is not None:
            self.seed(seed)

    @property
    def np_random(self):
        """The space's numpy Generator (seeded at random on first use unless seed() was called)."""
        if self._np_random is None:
            self.seed()
        return self._np_random

    def seed(self, seed=None):
        """Seeds the generator that sample() draws from; returns [the seed used]."""
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % (2**63))
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError("Box.seed: seed must be a non-negative int, got %r" % (seed,))
        self._np_random = np.random.default_rng(int(seed))
        return [int(seed)]

    def is_bounded(self, manner="both"):
        below, above = bool(np.all(np.isfinite(self.low))), bool(np.all(np.isfinite(self.high)))
        if manner == "both":
            return below and above
        if manner == "below":
            return below
        if manner == "above":
            return above
        raise ValueError("manner: 'both', 'below' or 'above'")

    def contains(self, x):
        """Whether x is an element: an array of this shape, of a dtype that casts to this
        one, inside the bounds (a Python list is converted first)."""
        if not isinstance(x, np.ndarray):
            try:
                x = np.asarray(x, dtype=self.dtype)
            except (ValueError, TypeError):
                return False
        return bool(np.can_cast(x.dtype, self.dtype) and x.shape == self.shape and
                    np.all(x >= self.low) and np.all(x <= self.high))

    __contains__ = contains

    def sample(self, mask=None):
        """A uniform draw inside the bounds (an unbounded side: a normal or shifted
        exponential draw, as Gymnasium does), from np_random."""
        if mask is not None:
            raise ValueError("Box.sample: masks are not supported for a Box")
        rng = self.np_random
        lo, hi = self.low.astype(np.float64), self.high.astype(np.float64)
        both, below, above = np.isfinite(lo) & np.isfinite(hi), np.isfinite(lo) & ~np.isfinite(hi), \
            ~np.isfinite(lo) & np.isfinite(hi)
        x = rng.normal(size=self.shape)
        x[below] = lo[below] + rng.exponential(size=self.shape)[below]
        x[above] = hi[above] - rng.exponential(size=self.shape)[above]
        x[both] = rng.uniform(lo[both], hi[both])
        return x.astype(self.dtype)

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype and
                np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

    def __repr__(self):
        return "Box(%s, %s, %s, %s)" % (self.low.min(), self.high.max(), self.shape, self.dtype)


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """What made the environment, as Gymnasium's EnvSpec names it."""

    id: str
    entry_point: str
    reward_threshold: object = None
    nondeterministic: bool = False
    max_episode_steps: object = None
    order_enforce: bool = True
    disable_env_checker: bool = False
    kwargs: dict = dataclasses.field(default_factory=dict)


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

    metadata = {"render_modes": ["rgb_array"], "render_fps": None}

    def __init__(self, scene, trial, frame_skip=10, max_force=20.0, render_mode=None):
        if frame_skip < 1:
            raise ValueError("frame_skip: must be >= 1")
        if not max_force > 0:
            raise ValueError("max_force: must be > 0")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError("render_mode: %r is not one of %s (or None)" % (render_mode,
                                                                            self.metadata["render_modes"]))
        self.scene = scene
        self.trial_name = trial
        self.frame_skip = int(frame_skip)
        self.max_force = float(max_force)
        self.render_mode = render_mode
        period = scene.dt * self.frame_skip
        # one step of the env holds for frame_skip control periods: its frame rate
        self.metadata = dict(self.metadata, render_fps=1.0 / period)
        self.spec = EnvSpec(id="keyhole/Targeting-v0", entry_point="keyhole.env:TargetingEnv",
                            max_episode_steps=int(math.ceil(scene.duration / period - 1e-9)),
                            kwargs={"trial": trial, "frame_skip": self.frame_skip, "max_force": self.max_force,
                                    "render_mode": render_mode})
        self.action_space = Box(-self.max_force, self.max_force, (3,))
        self.observation_space = Box(-np.inf, np.inf, (9,))
        self._trial = None
        self._f0 = np.zeros(3)
        self._W0 = np.zeros(3)
        self._np_random = None
        self._np_random_seed = None

    @property
    def np_random(self):
        """The environment's numpy Generator: seeded by reset(seed=...), else at random on first use."""
        if self._np_random is None:
            self._np_random_seed = int(np.random.SeedSequence().entropy % (2**63))
            self._np_random = np.random.default_rng(self._np_random_seed)
        return self._np_random

    @np_random.setter
    def np_random(self, value):
        self._np_random = value
        self._np_random_seed = -1  # unknown: set from outside

    @property
    def np_random_seed(self):
        """The seed np_random was made from (-1 when it was set directly)."""
        _ = self.np_random
        return self._np_random_seed

    @property
    def unwrapped(self):
        return self

    def __str__(self):
        return "<TargetingEnv<%s>>" % self.spec.id

    def __enter__(self):
        return self

    def __exit__(self, *args):
        self.close()
        return False

    def _obs(self, s):
        return np.concatenate([s.T_d - s.T_m, s.Wdot, s.W_m - self._W0])

    def reset(self, *, seed=None, options=None):
        """Start the trial again (settled, at t = 0). ``seed`` reseeds np_random and the
        trial's sensor noise (None: np_random goes on, the noise takes the scene's seed)."""
        if seed is not None:
            if not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError("seed: must be a non-negative int, got %r" % (seed,))
            self._np_random_seed = int(seed)
            self._np_random = np.random.default_rng(int(seed))
        if options is not None and not isinstance(options, dict):
            raise ValueError("options: must be a dict or None")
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
        """By render_mode: "rgb_array", the snapshot as an H x W x 3 uint8 array; None,
        nothing (a warning, as Gymnasium gives)."""
        if self.render_mode is None:
            warnings.warn("TargetingEnv.render(): render_mode is None (give render_mode='rgb_array')")
            return None
        if self._trial is None:
            raise RuntimeError("call reset() before render()")
        return self._trial.render(640, 480)

    def close(self):
        self._trial = None
