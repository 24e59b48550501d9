"""keyhole: robotic keyhole-surgery simulation from Python.

The C++ split of model and state, as Python objects:

* ``load_scene(path, overrides)`` builds an immutable :class:`Scene` (the world model,
  shared by every trial made from it, never copied);
* ``Trial(scene, name)`` is one trial's state, stepped from Python with the scene's
  own controller, or with your command: ``trial.step(f_W=...)`` (a force at W, N,
  added to gravity compensation), ``trial.step(W_d=...)`` (a target for the scene's
  PI at W, m) for ``controller.type: external``, and ``trial.step(J_hat=...)`` (the
  estimate the scene's tip law uses) for any tip law;
* ``run(scene, out=None)`` runs every trial, as ``keyhole run`` does (the same files
  when ``out`` is given);
* ``run_trial(scene, name, controller=fn)`` runs one trial with a Python callback;
* ``keyhole.env.TargetingEnv`` is a Gymnasium-style environment.

Units are SI throughout (m, s, N, rad); arrays are numpy float64 copies.
"""

import os as _os
import sys as _sys

# An installed package (pip's venv, the Debian package) reads the meshes it was
# installed with, from its environment's share/keyhole; one used from a build folder,
# the clone's (the module's own default). $KEYHOLE_ASSET_DIR, when set, wins.
_here = _os.path.dirname(_os.path.abspath(__file__))
_share = _os.path.join(_sys.prefix, "share", "keyhole", "assets")
if (not _os.environ.get("KEYHOLE_ASSET_DIR") and _os.path.isdir(_share)
        and _os.path.commonpath([_here, _os.path.abspath(_sys.prefix)]) == _os.path.abspath(_sys.prefix)):
    _os.environ["KEYHOLE_ASSET_DIR"] = _share

from ._keyhole import RunResult, Scene, SceneError, Snapshot, State, Trial, TrialResult
from ._keyhole import asset_dir
from ._keyhole import controllers as _controllers
from ._keyhole import load_scene as _load_scene
from ._keyhole import run as _run

__all__ = ["Scene", "SceneError", "Snapshot", "State", "Trial", "TrialResult", "RunResult",
           "load_scene", "run", "run_trial", "controllers", "asset_dir"]

_COMMAND_KEYS = ("f_W", "W_d", "J_hat")


def load_scene(path, overrides=None):
    """Load and validate a scene file; return a :class:`Scene`.

    ``overrides`` is a dict of key paths to values, as ``--set`` gives them on the
    command line, e.g. ``{"controller.kp": 80, "trials.0.delta_T": [0.01, 0, 0]}``.
    Values keep their Python type: a ``str`` is always a string (quoted, so ``"yes"``,
    ``"1e3"`` or ``"null"`` stays that text; ``{"controller.kp": "80"}`` is an error).
    A list of ``"key=value"`` strings instead is read as YAML, as ``--set`` is.

    Raises :class:`SceneError` (a ``ValueError``) with every problem found:
    ``err.errors`` is the list of ``FILE:LINE:COL: error: KEY.PATH: message`` lines.
    """
    return _load_scene(str(path), overrides)


def run(scene, out=None, threads=None):
    """Run every trial of ``scene``; return a :class:`RunResult`.

    ``result.trials`` holds each trial's ``summary`` (its entry of summary.json, a
    dict) and ``samples`` (every logged row as numpy arrays, see docs/python.md);
    ``result.summary`` is summary.json as a dict. With ``out``, the usual output folder
    is written exactly as ``keyhole run --out OUT`` writes it (only run.json says how
    it was started); ``out=""`` raises ``ValueError``. ``threads`` (default 1) runs
    trials in parallel; results do not depend on it. The GIL is released while the
    trials run; Ctrl-C raises ``KeyboardInterrupt`` within about 50 ms and leaves the
    output folder as it was.
    """
    return _run(scene, None if out is None else str(out), threads)


def controllers():
    """The controller types a scene may name (``controller.type``)."""
    return _controllers()


def _command(cmd):
    if cmd is None:
        return {}
    if not isinstance(cmd, dict):
        raise TypeError("the controller must return a dict with f_W, W_d and/or J_hat, got "
                        + type(cmd).__name__)
    for k in cmd:
        if k not in _COMMAND_KEYS:
            raise ValueError("unknown command key %r (keys: f_W, W_d, J_hat)" % (k,))
    return cmd


def run_trial(scene, name, controller, seed=None):
    """Run trial ``name`` of ``scene`` with a Python controller; return its TrialResult.

    ``controller(state)`` is called at the control rate (every ``scene.dt``) with the
    trial's :class:`State` and returns the command for that step: a dict with ``f_W``
    (force at W, N) or ``W_d`` (wrist target, m), and/or ``J_hat`` (3x3). A trial whose
    controller is ``external`` needs ``f_W`` or ``W_d`` every step. An exception raised
    by the callback stops this trial and propagates; other trials are not affected.
    """
    trial = Trial(scene, name, seed=seed)
    while not trial.done:
        trial.step(**_command(controller(trial.state)))
    return trial.result()
