"""decohere's environments in Gymnasium: registration, check_env, the vector env against N single envs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import decohere

IDS = sorted(decohere.registered_ids())


def test_every_registry_name_is_registered():
    assert len(IDS) == len(decohere.env_names()) >= 20
    assert "decohere/GridWorld-5x5-v0" in IDS and "decohere/FrozenLake-v1" in IDS and "decohere/CartPole-v1" in IDS


@pytest.mark.parametrize("gid", IDS)
def test_check_env_passes(gid):
    env = gym.make(gid).unwrapped
    check_env(env, skip_render_check=True)


def test_options_by_keyword():
    env = gym.make("decohere/FrozenLake-v1", slippery=True, encoding="onehot")
    assert env.unwrapped.name == "FrozenLake-v1:slippery:onehot"
    assert env.observation_space.shape == (16,)
    check_env(env.unwrapped, skip_render_check=True)
    with pytest.raises(ValueError, match="bogus"):
        gym.make("decohere/GridWorld-5x5-v0", options="bogus")


def test_frozenlake_binary_encoding_and_dynamics():
    env = gym.make("decohere/FrozenLake-v1")
    obs, _ = env.reset(seed=0)
    assert obs.tolist() == [0.0, 0.0, 0.0, 0.0] and env.observation_space.shape == (4,)
    obs, r, term, trunc, _ = env.step(1)  # down: state 4 = 0100
    assert obs.tolist() == [0.0, 1.0, 0.0, 0.0] and (r, term, trunc) == (0.0, False, False)


def test_cartpole_matches_gymnasium_bounds():
    ours, theirs = gym.make("decohere/CartPole-v1"), gym.make("CartPole-v1")
    assert np.allclose(ours.observation_space.high, theirs.observation_space.high.astype(np.float64))
    assert ours.action_space == theirs.action_space


@pytest.mark.parametrize("name", ["CartPole-v1", "FrozenLake-v1:slippery", "Acrobot-v1", "Pendulum-v1"])
def test_vector_env_equals_n_single_envs(name):
    n, steps = 4, 700
    vec = decohere.DecohereVectorEnv(name, n)
    ref = gym.vector.SyncVectorEnv([lambda: decohere.DecohereEnv(name) for _ in range(n)])
    assert vec.metadata["autoreset_mode"] == ref.metadata["autoreset_mode"]
    a, b = vec.reset(seed=11)[0], ref.reset(seed=11)[0]
    assert np.array_equal(a, b)
    vec.action_space.seed(3)
    done_somewhere = False
    for _ in range(steps):
        actions = vec.action_space.sample()
        x, y = vec.step(actions), ref.step(actions)
        for u, v in zip(x[:4], y[:4]):
            assert np.array_equal(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        done_somewhere |= bool(np.any(x[2] | x[3]))
    assert done_somewhere, "the run crossed at least one autoreset"


def test_vector_env_refuses_bad_actions():
    vec = decohere.DecohereVectorEnv("CartPole-v1", 2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="outside the action space Discrete"):
        vec.step([0, 5])
    with pytest.raises(ValueError, match="num_envs = 0"):
        decohere.DecohereVectorEnv("CartPole-v1", 0)


def test_unknown_names_are_refused_with_the_allowed_forms():
    with pytest.raises(ValueError) as e:
        decohere.DecohereEnv("MountainCar-v0")
    assert "MountainCar-v0" in str(e.value) and "CartPole" in str(e.value) and "\n" not in str(e.value)
