# keyhole.env.TargetingEnv follows Gymnasium's conventions and is reproducible by seed.
import numpy as np
import pytest

import keyhole
from keyhole.env import TargetingEnv
from conftest import scene_path

# fig08's plant with a noisy tip sensor: the seed matters from the first observation
NOISY = {"time.duration": 1.0, "sensors.tip": {"rate_hz": 100, "noise_sd": 1e-4}}


def make(**kw):
    return TargetingEnv(keyhole.load_scene(scene_path("scenes/paper/fig08.yaml"), NOISY), "tip", **kw)


def test_reset_with_a_seed_gives_the_same_first_observation():
    env = make()
    o1, info = env.reset(seed=7)
    o2, _ = env.reset(seed=7)
    o3, _ = env.reset(seed=8)
    assert o1.shape == env.observation_space.shape == (9,)
    assert np.array_equal(o1, o2)
    assert not np.array_equal(o1, o3)  # the seed reaches the sensor noise
    assert info["t"] == 0.0
    # and the same seed, the same episode
    env.reset(seed=7)
    a = [env.step(np.array([1.0, 0.0, 0.0]))[0] for _ in range(5)]
    env.reset(seed=7)
    b = [env.step(np.array([1.0, 0.0, 0.0]))[0] for _ in range(5)]
    assert np.array_equal(np.array(a), np.array(b))
    env.close()


def test_step_follows_the_gymnasium_conventions():
    env = make(frame_skip=10)
    assert env.action_space.shape == (3,) and np.all(env.action_space.high == 20.0)
    assert env.action_space.contains(np.zeros(3)) and not env.action_space.contains(np.full(3, 30.0))
    env.reset(seed=1)
    n, truncated, terminated = 0, False, False
    while not (truncated or terminated):
        obs, reward, terminated, truncated, info = env.step(np.zeros(3))
        n += 1
        assert obs.shape == (9,) and isinstance(reward, float)
        assert reward == pytest.approx(-info["error_m"] * 1e3)
    assert n == 50  # 1 s of 2 ms steps, 10 per env step
    assert truncated and not terminated and info["status"] != "diverged"
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(2))


def test_a_push_moves_the_tip_as_the_plant_says():
    # fig08's plant: T = T0 + J (W - W0), J_xx = -0.5: pushing W along +x moves T along -x
    env = make()
    env.reset(seed=1)
    x0 = env._trial.state.T[0]
    for _ in range(20):
        env.step(np.array([5.0, 0.0, 0.0]))
    s = env._trial.state
    assert s.W_m[0] - env._W0[0] > 1e-3
    assert s.T[0] - x0 == pytest.approx(-0.5 * (s.W[0] - env._W0[0]), rel=1e-6)
