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


# ---- Gymnasium's documented API, rule by rule (gymnasium.Env, gymnasium.spaces.Box) ----

def test_reset_returns_an_observation_of_the_space_and_an_info_dict():
    env = make()
    obs, info = env.reset(seed=3)
    assert isinstance(obs, np.ndarray) and obs.dtype == env.observation_space.dtype
    assert obs in env.observation_space and isinstance(info, dict)
    with pytest.raises(TypeError):
        env.reset(3)  # seed and options are keyword-only
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="options"):
        env.reset(options=[1])


def test_step_returns_the_five_tuple_of_the_api():
    env = make()
    env.reset(seed=3)
    out = env.step(env.action_space.sample())
    assert isinstance(out, tuple) and len(out) == 5
    obs, reward, terminated, truncated, info = out
    assert obs in env.observation_space and obs.dtype == env.observation_space.dtype
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    assert isinstance(info, dict)


def test_np_random_is_seeded_by_reset_and_reproducible():
    env = make()
    assert isinstance(env.np_random, np.random.Generator)  # made on first use
    env.reset(seed=11)
    assert env.np_random_seed == 11
    a = env.np_random.random(4)
    env.reset(seed=11)
    b = env.np_random.random(4)
    env.reset(seed=12)
    c = env.np_random.random(4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    env.reset()  # no seed: the generator goes on, it is not reseeded
    assert env.np_random_seed == 12
    env.np_random = np.random.default_rng(0)
    assert env.np_random_seed == -1  # set from outside: its seed is unknown


def test_the_same_seed_gives_the_same_episode_under_sampled_actions():
    def episode(seed):
        env = make()
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        rows = [obs]
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            rows.append(np.append(obs, r))
            done = term or trunc
        return rows

    a, b, c = episode(5), episode(5), episode(6)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_spaces_sample_contain_and_seed_as_a_box_does():
    env = make()
    space = env.action_space
    assert space.shape == (3,) and space.dtype == np.float64 and space.is_bounded()
    assert not env.observation_space.is_bounded() and env.observation_space.is_bounded("below") is False
    assert space.seed(21) == [21]
    s1 = [space.sample() for _ in range(5)]
    space.seed(21)
    s2 = [space.sample() for _ in range(5)]
    assert all(np.array_equal(x, y) for x, y in zip(s1, s2))
    assert all(x in space and x.dtype == space.dtype for x in s1)
    assert [0.0, 1.0, -2.0] in space  # a list is converted
    assert np.zeros(3, dtype=np.int64) in space  # ints cast to float64
    assert np.zeros(3, dtype=np.complex128) not in space
    assert np.zeros(4) not in space and np.full(3, 21.0) not in space and "abc" not in space
    obs = env.observation_space.sample()
    assert obs.shape == (9,) and np.all(np.isfinite(obs))
    with pytest.raises(ValueError):
        space.seed(-3)


def test_spec_metadata_and_render_mode_follow_the_api():
    env = make(frame_skip=10)
    assert env.spec.id == "keyhole/Targeting-v0" and env.spec.entry_point == "keyhole.env:TargetingEnv"
    assert env.spec.kwargs["frame_skip"] == 10 and env.unwrapped is env and "Targeting-v0" in str(env)
    assert env.metadata["render_modes"] == ["rgb_array"]
    assert env.metadata["render_fps"] == pytest.approx(1.0 / (env.scene.dt * 10))
    env.reset(seed=1)
    steps = 0
    while not any(env.step(np.zeros(3))[2:4]):
        steps += 1
    assert steps + 1 == env.spec.max_episode_steps  # the episode's length, as the spec says
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        make(render_mode="human")
    with make(render_mode="rgb_array") as env2:
        env2.reset(seed=1)
        try:
            img = env2.render()
        except RuntimeError as e:  # no EGL device: the clear error of Trial.render
            assert "rendering unavailable" in str(e)
        else:
            assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    assert env2._trial is None  # closed by the with-statement
