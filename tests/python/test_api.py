# The Python package against the C++ core it wraps: a controller and an estimator
# written in Python drive the same step as the built-in ones, run() writes what
# `keyhole run` writes, errors are located, ownership and threads are safe.
import filecmp
import gc
import json
import os
import re
import subprocess
import threading

import numpy as np
import pytest

import keyhole
from conftest import scene_path

FIG08 = scene_path("scenes/paper/fig08.yaml")


def eq6_in_python(trial, kp_scale=1.0):
    """The paper's tip law (eq. 6 into the PI at W, eq. 3), from trial.state and numpy."""
    g = trial.gains
    kp, ki, kd, dt = g["kp"] * kp_scale, g["ki"], g["kd"], g["dt"]
    integral = trial.state.integral.copy()  # the PI's integral where settling left it

    def law(s):
        nonlocal integral
        eps = np.linalg.solve(s.J_hat, s.T_d - s.T_m)  # the tip error brought back to W
        integral = integral + eps * dt
        return {"f_W": kp * eps + ki * integral - kd * s.Wdot}

    return law


def tip_path(trial, law=None):
    T = [trial.state.T]
    while not trial.done:
        trial.step(**(law(trial.state) if law else {}))
        T.append(trial.state.T)
    return np.array(T)


def test_eq6_written_in_python_reproduces_the_builtin_tip_trial():
    scene = keyhole.load_scene(FIG08)
    builtin = tip_path(keyhole.Trial(scene, "tip"))
    ext = keyhole.Trial(scene, "tip", controller="external")
    python = tip_path(ext, eq6_in_python(ext))
    assert builtin.shape == python.shape == (int(round(scene.duration / scene.dt)) + 1, 3)
    assert np.max(np.linalg.norm(python - builtin, axis=1)) <= 1e-9
    # the law really runs in Python: 1 % more kp is another trajectory
    ext2 = keyhole.Trial(scene, "tip", controller="external")
    perturbed = tip_path(ext2, eq6_in_python(ext2, 1.01))
    assert np.max(np.linalg.norm(perturbed - builtin, axis=1)) > 1e-9
    # and the tip converges as the paper's Fig. 8 tip law does (10 mm move, 1 mm)
    assert np.linalg.norm(python[-1] - builtin[-1]) <= 1e-9
    assert ext.result().status == "converged"


def test_run_trial_calls_the_controller_at_the_control_rate():
    scene = keyhole.load_scene(FIG08, {"time.duration": 1.0})
    calls = []
    ext = keyhole.Trial(scene, "tip", controller="external")
    law = eq6_in_python(ext)

    def counted(state):
        calls.append(state.t)
        return law(state)

    r = keyhole.run_trial(keyhole.load_scene(FIG08, {"time.duration": 1.0, "trials.1.controller.type": "external"}),
                          "tip", controller=counted)
    assert len(calls) == int(round(1.0 / scene.dt))
    assert np.allclose(np.diff(calls), scene.dt)
    ref = keyhole.run(scene).trials[1]
    assert np.max(np.abs(r.samples["T"] - ref.samples["T"])) <= 1e-9


def test_a_J_hat_from_python_is_the_one_the_tip_law_uses():
    J = [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
    exact = keyhole.load_scene(FIG08, {"time.duration": 5, "trials.1.controller.J_hat0": J})
    ref = tip_path(keyhole.Trial(exact, "tip"))
    t = keyhole.Trial(keyhole.load_scene(FIG08, {"time.duration": 5}), "tip")
    given = [t.state.T]
    while not t.done:
        t.step(J_hat=np.array(J))
        given.append(t.state.T)
    assert np.array_equal(np.array(given), ref)
    assert np.array_equal(t.state.J_hat, np.array(J, dtype=float))


def test_run_writes_the_same_files_as_the_command_line(tmp_path, keyhole_bin):
    scene = keyhole.load_scene(FIG08, {"time.duration": 4})
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    res = keyhole.run(scene, out=py_out, threads=2)
    subprocess.run([keyhole_bin, "run", FIG08, "--set", "time.duration=4", "--out", str(cli_out)],
                   check=True, capture_output=True)
    files = sorted(p.relative_to(py_out).as_posix() for p in py_out.rglob("*") if p.is_file())
    cli_files = sorted(p.relative_to(cli_out).as_posix() for p in cli_out.rglob("*") if p.is_file())
    assert files == cli_files and "summary.json" in files and "trials/tip.csv" in files
    for f in files:
        if f == "run.json":
            continue
        assert filecmp.cmp(py_out / f, cli_out / f, shallow=False), f
    a, b = json.loads((py_out / "run.json").read_text()), json.loads((cli_out / "run.json").read_text())
    assert a["writer"] == "keyhole.run (Python)" and b["writer"] == "keyhole run"
    assert a["files_sha256"] == b["files_sha256"]
    # the result holds every row of the CSV, and the summary is summary.json's
    csv = np.loadtxt(py_out / "trials" / "tip.csv", delimiter=",", skiprows=1)
    tip = [t for t in res.trials if t.name == "tip"][0]
    assert tip.samples["t"].shape == (csv.shape[0],)
    assert np.array_equal(tip.samples["T"], csv[:, 7:10])
    assert res.summary == json.loads((py_out / "summary.json").read_text())
    # a folder that is not keyhole's is refused, as on the command line
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    with pytest.raises(FileExistsError):
        keyhole.run(scene, out=other)
    assert (other / "notes.txt").read_text() == "keep"


def test_scene_errors_carry_every_located_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ntime:\n  duration: -1\ncontroller:\n  kp: fast\ntrials:\n  - {name: a, delta_T: [0, 0]}\n")
    with pytest.raises(keyhole.SceneError) as e:
        keyhole.load_scene(bad)
    errors = e.value.errors
    assert len(errors) == 3
    assert errors[0].startswith(str(bad) + ":3:13: error: time.duration: ")
    assert errors[1].startswith(str(bad) + ":5:7: error: controller.kp: expected a number")
    assert errors[2].startswith(str(bad) + ":7:24: error: trials.0.delta_T: ")
    assert isinstance(e.value, ValueError)
    with pytest.raises(keyhole.SceneError) as e:
        keyhole.load_scene(FIG08, {"controller.kp": -3})
    assert e.value.errors[0].startswith("--set controller.kp=-3:1:1: error: controller.kp: ")


def test_dropping_the_scene_while_a_trial_runs_is_safe():
    t = keyhole.Trial(keyhole.load_scene(FIG08, {"time.duration": 2}), "tip")
    gc.collect()
    t.step(500)
    assert t.state.t == pytest.approx(1.0)
    t.reset()
    gc.collect()
    assert not t.step(2000)
    assert t.result().status in ("converged", "not_converged")


def test_state_arrays_have_the_documented_shapes_and_units():
    s = keyhole.load_scene(scene_path("scenes/orifices/fulcrum.yaml"), {"time.duration": 0.5})
    t = keyhole.Trial(s, s.trials[0])
    st = t.state
    for k, shape in {"q": (6,), "qdot": (6,), "W": (3,), "Wdot": (3,), "T": (3,), "T_d": (3,), "F": (3,),
                     "W_m": (3,), "T_m": (3,), "J_hat": (3, 3), "integral": (3,)}.items():
        a = getattr(st, k)
        assert a.shape == shape and a.dtype == np.float64, k
    assert st.t == 0.0 and st.mode == "adjust" and not st.done
    # metres: the tip is the instrument's length from W (fulcrum scene: 0.30 m probe)
    assert np.linalg.norm(st.T - st.W) == pytest.approx(0.30, abs=1e-9)
    # seconds: n steps of dt
    t.step(100)
    assert t.state.t == pytest.approx(100 * s.dt)
    # the state is a copy taken when asked
    assert st.t == 0.0
    p = t.probe()
    assert p["J"].shape == (3, 3) and p["pivot"].shape == (3,)
    assert t.state.t == pytest.approx(100 * s.dt)  # the probe disturbed nothing
    r = t.result()
    assert r.samples["q"].shape[1] == 6 and r.samples["J_hat"].shape[1:] == (3, 3)


def test_bad_commands_raise_and_change_nothing():
    t = keyhole.Trial(keyhole.load_scene(FIG08), "tip", controller="external")
    before = t.state
    for kwargs, word in [({"f_W": [1.0, 2.0]}, "f_W"), ({"f_W": [0, np.nan, 0]}, "f_W"),
                         ({"W_d": "abc"}, "W_d"), ({"J_hat": np.eye(2)}, "J_hat"),
                         ({"f_W": [0, 0, 0], "W_d": [0, 0, 0]}, "f_W")]:
        with pytest.raises(ValueError, match=word):
            t.step(**kwargs)
    with pytest.raises(RuntimeError, match="external controller"):
        t.step()
    with pytest.raises(RuntimeError, match="external controller"):
        t.step(J_hat=np.eye(3))
    after = t.state
    assert after.t == before.t and np.array_equal(after.q, before.q) and np.array_equal(after.T, before.T)
    with pytest.raises(ValueError, match="controller"):
        keyhole.Trial(keyhole.load_scene(FIG08), "tip", controller="pid")
    with pytest.raises(KeyError, match="no trial named"):
        keyhole.Trial(keyhole.load_scene(FIG08), "nope")
    # the command line refuses a scene whose trial needs a program's commands
    with pytest.raises(keyhole.SceneError, match="external controller"):
        keyhole.run(keyhole.load_scene(FIG08, {"trials.1.controller.type": "external"}))


def test_a_failing_callback_stops_its_trial_only():
    scene = keyhole.load_scene(FIG08, {"time.duration": 2, "trials.1.controller.type": "external"})
    out = {}

    def bad(state):
        if state.t > 0.5:
            raise ZeroDivisionError("the user's law failed")
        return {"f_W": [0.0, 0.0, 0.0]}

    def good():
        out["good"] = keyhole.run_trial(scene, "wrist", controller=lambda s: None)

    th = threading.Thread(target=good)
    th.start()
    with pytest.raises(ZeroDivisionError):
        keyhole.run_trial(scene, "tip", controller=bad)
    th.join()
    ref = keyhole.run(keyhole.load_scene(FIG08, {"time.duration": 2})).trials[0]
    assert np.array_equal(out["good"].samples["T"], ref.samples["T"])


def test_python_threads_run_separate_trials():
    scene = keyhole.load_scene(FIG08, {"time.duration": 4})
    ref = [keyhole.Trial(scene, n) for n in scene.trials]
    for t in ref:
        t.step(10**6)
    trials = [keyhole.Trial(scene, n) for n in scene.trials for _ in range(2)]
    ths = [threading.Thread(target=t.step, args=(10**6,)) for t in trials]
    for th in ths:
        th.start()
    for th in ths:
        th.join()
    for i, t in enumerate(trials):
        assert np.array_equal(t.state.T, ref[i // 2].state.T)


def test_render_gives_an_image_or_a_clear_error():
    t = keyhole.Trial(keyhole.load_scene(scene_path("scenes/orifices/fulcrum.yaml"), {"time.duration": 0.2}),
                      "tip_x")
    try:
        img = t.render(160, 120)
    except RuntimeError as e:
        assert "rendering unavailable" in str(e)
        return
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10  # something is drawn
    with pytest.raises(ValueError, match="width"):
        t.render(0, 10)


def test_the_null_backend_raises_a_clear_error():
    code = ("import keyhole\n"
            "t = keyhole.Trial(keyhole.load_scene(%r, {'time.duration': 0.2}), 'tip')\n"
            "try:\n    t.render(64, 48)\nexcept RuntimeError as e:\n    print('refused:', e)\n") % FIG08
    env = dict(os.environ, KEYHOLE_RENDER="null")
    p = subprocess.run([os.sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert p.stdout.startswith("refused: rendering unavailable")


def test_run_refuses_an_empty_out(tmp_path, monkeypatch):
    # "" is no folder: not out/<scene name> in the working directory, unasked
    monkeypatch.chdir(tmp_path)
    scene = keyhole.load_scene(FIG08, {"time.duration": 0.1})
    with pytest.raises(ValueError, match="out: empty path"):
        keyhole.run(scene, out="")
    assert os.listdir(tmp_path) == []


def test_a_str_override_stays_a_string():
    # a str is quoted for the scene: not read as null, a number, a bool or a map
    s = keyhole.load_scene(FIG08, {"name": "null", "trials.1.controller": {"type": "adaptive"}})
    assert s.name == "null"
    assert s.overrides == ['name="null"', 'trials.1.controller={"type": "adaptive"}']
    assert keyhole.Trial(s, "tip").controller == "adaptive"
    for text in ("1e3", "80"):
        with pytest.raises(keyhole.SceneError, match="expected a number, got the string '%s'" % text):
            keyhole.load_scene(FIG08, {"controller.kp": text})
    with pytest.raises(keyhole.SceneError, match="expected true or false"):
        keyhole.load_scene(FIG08, {"controller.anti_windup": "yes"})
    # quotes, backslashes and control characters survive the escaping
    with pytest.raises(keyhole.SceneError, match=re.escape("(got 'a: \"b\\c\\td')")):  # the tab shown escaped
        keyhole.load_scene(FIG08, {"name": 'a: "b\\c\td'})
    # the "key=value" form stays YAML, as --set
    assert keyhole.load_scene(FIG08, ["controller.kp=80"]).overrides == ["controller.kp=80"]


# A child that sends itself SIGINT while C++ works: KeyboardInterrupt must arrive at
# once (not when the call returns, hours later), and the trial must go on from there.
_INTERRUPT = """
import json, os, signal, sys, threading, time
import keyhole
scene = keyhole.load_scene(sys.argv[1], {"time.duration": 10000})
sent = []
def fire():
    sent.append(time.monotonic())
    os.kill(os.getpid(), signal.SIGINT)
def interrupted(call):
    threading.Timer(0.3, fire).start()
    try:
        call()
    except KeyboardInterrupt:
        return time.monotonic() - sent.pop()
    raise SystemExit("no KeyboardInterrupt")
out = {}
t = keyhole.Trial(scene, "tip")
out["step_s"] = interrupted(lambda: t.step(10**9))
out["steps"] = round(t.t / scene.dt)
t.step(10)
ref = keyhole.Trial(scene, "tip")
ref.step(out["steps"] + 10)
out["same"] = bool((t.state.T == ref.state.T).all() and t.t == ref.t)
out["run_s"] = interrupted(lambda: keyhole.run(scene, threads=2))
out["run_out_s"] = interrupted(lambda: keyhole.run(scene, out=sys.argv[2]))
out["left"] = os.listdir(os.path.dirname(sys.argv[2]))
print(json.dumps(out))
"""


def test_ctrl_c_interrupts_step_and_run_at_once(tmp_path):
    p = subprocess.run([os.sys.executable, "-c", _INTERRUPT, FIG08, str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["step_s"] < 1.0 and out["run_s"] < 1.0 and out["run_out_s"] < 1.0, out
    assert out["steps"] > 0 and out["same"], out
    assert out["left"] == [], out  # the output folder as it was: none


def test_reprs_say_what_each_object_is():
    scene = keyhole.load_scene(FIG08, {"time.duration": 0.2})
    assert repr(scene).startswith("<keyhole.Scene 'fig08' from ") and "trials>" in repr(scene)
    t = keyhole.Trial(scene, "tip")
    assert repr(t) == "<keyhole.Trial 'tip' (tip) of scene 'fig08': t = 0.000 s, running>"
    t.step(50)
    s = t.state
    err_mm = np.linalg.norm(s.T_d - s.T) * 1e3
    assert repr(s) == "<keyhole.State t = %.3f s (adjust): |T_d - T| %.3f mm, |F| %.3f N>" % (
        s.t, err_mm, np.linalg.norm(s.F))
    t.step(10000)
    assert repr(t).endswith("s, ended>")
    r = keyhole.run(scene)
    statuses = [x.status for x in r.trials]
    assert repr(r).startswith("<keyhole.RunResult: %d trials (" % len(statuses))
    for st in set(statuses):
        assert "%d %s" % (statuses.count(st), st) in repr(r)


def test_a_trial_shows_itself_in_a_notebook_as_png():
    import io
    t = keyhole.Trial(keyhole.load_scene(FIG08, {"time.duration": 0.2}), "tip")
    png = t._repr_png_()
    if png is None:  # no renderer here: the notebook shows the text repr
        with pytest.raises(RuntimeError, match="rendering unavailable"):
            t.render(64, 48)
        return
    from PIL import Image
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    img = Image.open(io.BytesIO(png))
    assert img.size == (480, 360) and img.mode == "RGB"
    # the same pixels as render() gives
    assert np.array_equal(np.asarray(img), t.render(480, 360))
