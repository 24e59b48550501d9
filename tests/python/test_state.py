# Trial.set_state / snapshot / restore: the joints set as MuJoCo's qpos / qvel are,
# the kinematics following at once; a restored snapshot replays the same future.
import numpy as np
import pytest

import keyhole
from conftest import scene_path

FOAM = {"time.duration": 3.0, "render.times": [0]}


def foam_trial(name="tip_x", scene=None):
    scene = scene or keyhole.load_scene(scene_path("scenes/orifices/foam.yaml"), FOAM)
    return keyhole.Trial(scene, name)


def test_set_state_moves_the_kinematics_at_once_and_back_exactly():
    t = foam_trial()
    s0 = t.state
    q = s0.q.copy()
    q[1] += 0.02
    t.set_state(q=q)
    s1 = t.state
    assert np.array_equal(s1.q, q) and np.array_equal(s1.qdot, s0.qdot)  # None keeps qdot
    assert np.linalg.norm(s1.W - s0.W) > 1e-3  # joint 2 moved the wrist
    assert np.array_equal(s1.W_m, s1.W)  # the encoders read it (no resolution set)
    assert s1.t == s0.t  # the clock does not move
    t.set_state(q=s0.q)
    s2 = t.state
    assert np.array_equal(s2.W, s0.W) and np.array_equal(s2.T, s0.T)


def test_the_wrist_velocity_is_the_jacobian_of_the_set_joint_velocities():
    # state.Wdot after set_state(qdot=v) against the finite-difference Jacobian of W(q)
    t = foam_trial()
    q0 = t.state.q.copy()
    h = 1e-6
    J = np.zeros((3, 3))
    for i in range(3):
        dq = np.zeros(6)
        dq[i] = h
        t.set_state(q=q0 + dq)
        Wp = t.state.W
        t.set_state(q=q0 - dq)
        Wm = t.state.W
        J[:, i] = (Wp - Wm) / (2 * h)
    v = np.array([0.1, -0.2, 0.05, 0.3, 0.0, 0.0])
    t.set_state(q=q0, qdot=v)
    np.testing.assert_allclose(t.state.Wdot, J @ v[:3], rtol=1e-6, atol=1e-9)


def test_a_restored_snapshot_replays_the_same_future():
    scene = keyhole.load_scene(scene_path("scenes/orifices/foam.yaml"), FOAM)
    t = foam_trial(scene=scene)
    t.step(200)
    snap = t.snapshot()
    assert snap.t == pytest.approx(t.t) and np.array_equal(snap.q, t.state.q)
    t.step(300)
    first = t.state
    t.restore(snap)
    assert np.array_equal(t.state.q, snap.q)
    t.step(300)
    again = t.state
    # the tissue, the joints and the PI's integral came back: the same 0.3 s again
    np.testing.assert_array_equal(again.q, first.q)
    np.testing.assert_array_equal(again.F, first.F)
    # and another trial of the same Scene takes it too (not one of the same file
    # loaded again: another model)
    u = foam_trial("tip_z", scene)
    u.restore(snap)
    assert np.array_equal(u.state.q, snap.q)
    with pytest.raises(ValueError, match="another scene"):
        foam_trial("tip_z").restore(snap)


def test_bad_states_are_refused_and_change_nothing():
    t = foam_trial()
    before = t.state
    with pytest.raises(ValueError, match="q: expected 6 numbers"):
        t.set_state(q=np.zeros(5))
    with pytest.raises(ValueError, match="qdot: not finite"):
        t.set_state(qdot=np.full(6, np.nan))
    q = before.q.copy()
    q[2] = 100.0
    with pytest.raises(ValueError, match="limits"):
        t.set_state(q=q)
    with pytest.raises(TypeError):
        t.set_state(before.q)  # keyword-only, as the API says
    assert np.array_equal(t.state.q, before.q) and np.array_equal(t.state.W, before.W)
    other = keyhole.Trial(keyhole.load_scene(scene_path("scenes/orifices/rectal.yaml"),
                                             {"time.duration": 1.0, "render.times": [0]}), "tip_z")
    with pytest.raises(ValueError, match="another scene"):
        t.restore(other.snapshot())
    # the jacobian plant holds the passive joints
    fig = keyhole.Trial(keyhole.load_scene(scene_path("scenes/paper/fig08.yaml"), {"time.duration": 0.1}), "tip")
    q = fig.state.q.copy()
    q[4] += 0.1
    with pytest.raises(ValueError, match="held"):
        fig.set_state(q=q)
    fig.step(1000)
    assert fig.done
    with pytest.raises(RuntimeError, match="ended"):
        fig.set_state(q=fig.state.q)
