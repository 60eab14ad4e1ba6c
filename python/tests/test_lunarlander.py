"""A short LunarLander run learns: seed 004's DQN (MLP 8 → 128 → 4) on Gymnasium's LunarLander-v3.

Needs Box2D (``pip install "gymnasium[box2d]"``); skipped without it. About 10 s.
"""

import os
import sys

import pytest

# `python -m pytest` from python/ puts the source tree first on sys.path, and its decohere/ has no compiled
# _native (a non-editable install keeps that in site-packages): drop it so the installed package is used.
_SRC = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if not any(f.startswith("_native") for f in os.listdir(os.path.join(_SRC, "decohere"))):
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _SRC]

np = pytest.importorskip("numpy")
gym = pytest.importorskip("gymnasium")
pytest.importorskip("Box2D")

import decohere  # noqa: E402

EPISODES = 60
WINDOW = 15


def _agent(env, seed):
    # The defaults of examples/lunarlander_dqn.py.
    return decohere.DQN(
        env,
        model={"kind": "mlp", "hidden": [128], "activation": "relu"},
        seed=seed,
        gamma=0.99,
        batch_size=64,
        memory=6500,
        train_every=4,
        learning_starts=1000,
        target={"hard": {"every": 500}},
        exploration={"multiplicative": {"start": 1.0, "floor": 0.01, "decay": 0.985}},
        loss="huber",
        adam={"learning_rates": [1e-3] * 4, "amsgrad": False, "epsilon": 1e-8},
    )


def _returns(seed, episodes):
    env = gym.make("LunarLander-v3")
    agent = _agent(env, seed)
    assert agent.param_len == 8 * 128 + 128 + 128 * 4 + 4
    return np.array([e.episode_return for e in decohere.train(env, agent, episodes, seed=seed)])


def test_short_lunarlander_run_learns():
    # Seeds 0-5 rise by 95-205 from the first 15 episodes (ε ≈ 1, about −220) to the last 15 (about −65).
    r = _returns(0, EPISODES)
    first, last = r[:WINDOW].mean(), r[-WINDOW:].mean()
    assert last > first + 50, f"mean return of the last {WINDOW} episodes {last:.1f} vs the first {WINDOW} {first:.1f}"


def test_lunarlander_run_is_reproducible():
    np.testing.assert_array_equal(_returns(3, 20), _returns(3, 20))
