"""Bad input at the Python boundary: one ValueError with a one-line message per class of mistake."""

import gymnasium as gym
import numpy as np
import pytest

import decohere


def one_line(excinfo, *words):
    msg = str(excinfo.value)
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, msg


def agent():
    return decohere.Agent("CartPole-v1", model={"kind": "mlp", "hidden": [8]}, seed=0)


def test_wrong_observation_shape():
    with pytest.raises(ValueError) as e:
        agent().act(np.zeros(3))
    one_line(e, "obs", "3", "4")
    with pytest.raises(ValueError) as e:
        agent().act(np.zeros((2, 4)))
    one_line(e, "obs", "(2, 4)")


def test_wrong_dtype():
    with pytest.raises(ValueError) as e:
        agent().act(np.array(["a", "b", "c", "d"]))
    one_line(e, "obs", "dtype")
    with pytest.raises(ValueError) as e:
        agent().observe(np.zeros(4), 0, "much", np.zeros(4), False)
    one_line(e, "reward", "much")


def test_nan():
    with pytest.raises(ValueError) as e:
        agent().act(np.array([0.0, np.nan, 0.0, 0.0]))
    one_line(e, "obs", "NaN")
    with pytest.raises(ValueError) as e:
        agent().observe(np.zeros(4), 1, float("nan"), np.zeros(4), False)
    one_line(e, "reward", "NaN")


def test_bad_action():
    with pytest.raises(ValueError) as e:
        agent().observe(np.zeros(4), 7, 1.0, np.zeros(4), False)
    one_line(e, "action 7", "Discrete(2)")
    with pytest.raises(ValueError) as e:
        agent().observe(np.zeros(4), 0.5, 1.0, np.zeros(4), False)
    one_line(e, "action", "0.5")


def test_unknown_preset_algo_and_mode():
    with pytest.raises(ValueError) as e:
        decohere.Agent(preset="seed999")
    one_line(e, "seed999", "tfq-tutorial")
    with pytest.raises(ValueError) as e:
        decohere.Agent("CartPole-v1", algo="sac")
    one_line(e, "sac", "dqn")
    with pytest.raises(ValueError) as e:
        agent().act(np.zeros(4), mode="explore")
    one_line(e, "explore", "greedy")


def test_continuous_env_given_to_dqn():
    with pytest.raises(ValueError) as e:
        decohere.DQN(gym.make("Pendulum-v1"), model={"kind": "mlp"})
    one_line(e, "dqn", "Box", "ppo")


def test_unsupported_spaces():
    with pytest.raises(ValueError) as e:
        decohere.DQN(gym.make("FrozenLake-v1"), model={"kind": "mlp"})
    one_line(e, "Discrete(16)", "observation space")
    with pytest.raises(ValueError) as e:
        decohere.Agent(model={"kind": "mlp"})
    one_line(e, "env")


def test_bad_hyperparameters_and_config_keys():
    with pytest.raises(ValueError) as e:
        decohere.DQN("CartPole-v1", model={"kind": "mlp"}, gama=0.9)
    one_line(e, "gama")
    with pytest.raises(ValueError) as e:
        decohere.DQN("CartPole-v1", model={"kind": "vqc", "layers": 0})
    one_line(e, "layers")
    with pytest.raises(ValueError) as e:
        decohere.DQN("CartPole-v1", model={"kind": "mlp"}, noise=2.0)
    one_line(e, "2")


def test_env_that_does_not_fit_the_agent():
    a = agent()
    with pytest.raises(ValueError) as e:
        decohere.train(gym.make("Acrobot-v1"), a, 1)
    one_line(e, "observation length 6", "observation length 4")
    with pytest.raises(ValueError) as e:
        decohere.train(gym.make("CartPole-v1"), a, 0)
    one_line(e, "episodes = 0")


def test_bad_params_and_checkpoints(tmp_path):
    a = agent()
    with pytest.raises(ValueError) as e:
        a.params = np.zeros(3)
    one_line(e, "params has 3 values")
    (tmp_path / "bad.json").write_text("{\"format\": \"other/9\"}")
    with pytest.raises(ValueError) as e:
        decohere.Agent.load(tmp_path / "bad.json")
    one_line(e, "other/9")
    with pytest.raises(ValueError) as e:
        decohere.Agent.load(tmp_path / "missing.json")
    one_line(e, "missing.json")


def test_bad_cli_arguments():
    with pytest.raises(ValueError) as e:
        decohere.cli("train", "--preset", "nope")
    one_line(e, "nope")
    with pytest.raises(ValueError) as e:
        decohere.cli("frobnicate")
    one_line(e, "frobnicate")
