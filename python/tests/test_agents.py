"""Agents from Python: the CLI's bits for the same preset and seed, checkpoints both ways, learning on
Gymnasium's own CartPole-v1, every algorithm on Gymnasium environments."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest

import decohere
from conftest import load_json


def python_loop(preset, seed, episodes):
    """Trains ``preset`` from Python with the step-by-step interface on decohere's own environment, the
    training stream seeded as ``decohere train --seed`` seeds it."""
    agent = decohere.Agent(preset=preset, seed=seed)
    env = decohere.DecohereEnv(agent.env_name)
    curve = decohere.train(env, agent, episodes, seed=decohere.env_seed(seed))
    return agent, curve


@pytest.mark.parametrize("preset, episodes", [("seed003-frozenlake", 12), ("tfq-tutorial", 6), ("seed002-ppo-mlp", 4)])
def test_python_training_equals_the_cli_bit_for_bit(cli, tmp_path, preset, episodes):
    out = tmp_path / "run"
    cli("train", "--preset", preset, "--seed", "5", "--episodes", str(episodes), "--out", str(out), "--quiet")
    agent, curve = python_loop(preset, 5, episodes)
    rows = (out / "curve.csv").read_text().splitlines()[1:]
    assert len(rows) == episodes
    for e, row in zip(curve, rows):
        cols = row.split(",")
        assert float(cols[1]) == e.episode_return and int(cols[2]) == e.steps
    theirs = load_json(out / "checkpoint.json")["params"]
    assert agent.checkpoint()["params"] == theirs


@pytest.mark.parametrize("preset", ["seed003-frozenlake", "seed003-cartpole-mlp"])
def test_rust_episode_loop_equals_the_python_loop(preset):
    a, curve = python_loop(preset, 2, 8)
    b = decohere.Agent(preset=preset, seed=2)
    env = decohere.DecohereEnv(b.env_name)
    for i, e in enumerate(curve):
        r = b.run_episode(env, seed=decohere.env_seed(2) if i == 0 else None)
        assert (r.episode_return, r.steps) == (e.episode_return, e.steps)
    with pytest.raises(ValueError, match="decohere.train"):
        b.run_episode(gym.make("CartPole-v1"))
    assert np.array_equal(a.params, b.params)


def test_a_python_checkpoint_evaluates_with_the_cli(cli, tmp_path):
    agent, _ = python_loop("seed003-frozenlake", 0, 5)
    path = tmp_path / "py.json"
    agent.save(path, metrics={"from": "python"})
    out = json.loads(cli("q-values", "--checkpoint", str(path), "--obs", "0,1,0,0"))
    assert out["q_values"] == agent.q_values([0, 1, 0, 0]).tolist()
    assert out["expectations"] == agent.expectations([0, 1, 0, 0]).tolist()
    cli("eval", "--checkpoint", str(path), "--episodes", "3")


def test_a_cli_checkpoint_loads_in_python(cli, tmp_path):
    out = tmp_path / "run"
    cli("train", "--preset", "tfq-tutorial", "--seed", "1", "--episodes", "5", "--out", str(out), "--quiet")
    q = json.loads(cli("q-values", "--checkpoint", str(out / "checkpoint.json"), "--obs", "0.01,0.2,-0.03,0.1"))
    agent = decohere.Agent.load(out / "checkpoint.json")
    assert agent.q_values([0.01, 0.2, -0.03, 0.1]).tolist() == q["q_values"]
    assert agent.env_name == "CartPole-v1" and agent.config["model"]["kind"] == "vqc"
    noisy = decohere.Agent.load(out / "checkpoint.json", noise=0.01)
    assert noisy.q_values([0.01, 0.2, -0.03, 0.1]).tolist() != q["q_values"]


def test_a_gymnasium_env_checkpoint_records_shapes_only(tmp_path):
    env = gym.make("Acrobot-v1")
    agent = decohere.DQN(env, model={"kind": "mlp", "hidden": [16]}, seed=0)
    decohere.train(env, agent, 2, seed=0)
    agent.save(tmp_path / "a.json")
    ck = load_json(tmp_path / "a.json")
    assert "env" not in ck and ck["model"]["inputs"] == 6 and ck["model"]["outputs"] == 3
    back = decohere.Agent.load(tmp_path / "a.json")
    obs = env.reset(seed=1)[0]
    assert np.array_equal(back.q_values(obs), agent.q_values(obs))


def test_dqn_learns_gymnasium_cartpole_to_the_tutorials_criterion():
    """The TFQ tutorial's VQC agent on Gymnasium's own CartPole-v1 (its physics, its numpy reset stream):
    trained until the last 10 returns average 500, the tutorial's stopping rule. Seed 1 reaches it in 803
    episodes (measured; other seeds take 1 190–1 500 or not within 2 000 — RL seeds vary)."""
    env = gym.make("CartPole-v1")
    agent = decohere.DQN(env, preset="tfq-tutorial", seed=1)
    returns = []

    def solved(e):
        returns.append(e.episode_return)
        return len(returns) >= 10 and np.mean(returns[-10:]) >= 500

    decohere.train(env, agent, 2000, callback=solved, seed=1)
    assert solved.__closure__ is not None and np.mean(returns[-10:]) >= 500, len(returns)
    assert np.mean(decohere.evaluate(env, agent, 10, seed=123)) > 400


@pytest.mark.parametrize("algo", ["reinforce", "a2c", "ppo"])
def test_policy_gradient_agents_train_on_gymnasium(algo):
    env = gym.make("CartPole-v1")
    agent = decohere.Agent(env, algo=algo, model={"kind": "mlp", "hidden": [12]}, seed=0)
    before = agent.params
    curve = decohere.train(env, agent, 12, seed=0)  # REINFORCE updates after batches of 10 episodes
    assert len(curve) == 12 and not np.array_equal(agent.params, before)
    p = agent.outputs(env.reset(seed=0)[0])
    assert abs(p.sum() - 1) < 1e-12 and p.shape == (2,)


def test_continuous_ppo_on_gymnasium_pendulum():
    env = gym.make("Pendulum-v1")
    agent = decohere.PPO(env, preset="pendulum-ppo", seed=0)
    a = agent.act(env.reset(seed=0)[0])
    assert a.shape == (1,) and np.isfinite(a[0])  # a Gaussian sample; the loop clips it to the box for step
    curve = decohere.train(env, agent, 2, seed=0)
    assert [e.steps for e in curve] == [200, 200]
    assert all(math.isfinite(e.episode_return) for e in curve)


class Chain(gym.Env):
    """A user's own environment: walk right along 5 cells to the goal, at most 20 steps."""

    def __init__(self):
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)

    def _obs(self):
        return np.array([self.pos / 4, 1.0 if self.pos == 4 else 0.0], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos, self.t = 0, 0
        return self._obs(), {}

    def step(self, a):
        self.pos = min(4, self.pos + 1) if a == 1 else max(0, self.pos - 1)
        self.t += 1
        done = self.pos == 4
        return self._obs(), 1.0 if done else -0.01, done, self.t >= 20 and not done, {}


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_dqn_learns_a_user_environment_that_passes_check_env(seed):
    """float32 observations from the user's env; after 150 episodes the greedy walk goes straight right
    (measured: every seed of 0-3; at 60 episodes two of four still wander)."""
    from gymnasium.utils.env_checker import check_env

    check_env(Chain(), skip_render_check=True)
    env = Chain()
    agent = decohere.DQN(env, model={"kind": "mlp", "hidden": [16]}, seed=seed, learning_starts=16, train_every=1)
    decohere.train(env, agent, 150, seed=seed)
    assert decohere.evaluate(env, agent, 3, seed=0) == pytest.approx([0.97] * 3)  # 4 steps right


def test_c51_on_a_gymnasium_env_and_its_checkpoint_keeps_the_support(tmp_path):
    """C51 with prioritized replay on Gymnasium's Acrobot: an MLP's logits and a VQC under its categorical
    head; Q-values are means over the support, and a checkpoint without an env restores them exactly."""
    env = gym.make("Acrobot-v1")
    for model in ({"kind": "mlp", "hidden": [32, 32]}, {"kind": "vqc", "layers": 2}):
        agent = decohere.C51(
            env, model=model, seed=0, atoms=21, v_min=-500.0, v_max=0.0, prioritized={}, learning_starts=64, batch_size=16
        )
        decohere.train(env, agent, 2, seed=0)
        q = agent.q_values(env.reset(seed=1)[0])
        assert q.shape == (3,) and np.all((q >= -500) & (q <= 0)), q
        agent.save(tmp_path / "c.json")
        ck = load_json(tmp_path / "c.json")
        assert ck["algo"] == "c51" and ck["algo_state"]["support"] == [21.0, -500.0, 0.0]
        assert ("categorical_head" in ck["algo_state"]) == (model["kind"] == "vqc")
        back = decohere.Agent.load(tmp_path / "c.json")
        obs = env.reset(seed=2)[0]
        assert np.array_equal(back.q_values(obs), agent.q_values(obs))
