#!/usr/bin/env python3
"""Records Gymnasium trajectories for the golden tests of decohere's environments (tests/tests/envs_golden.rs).

Usage (from the repository root):

    python3.11 -m venv /work/venv-golden
    /work/venv-golden/bin/pip install -r tests/golden/requirements.txt
    /work/venv-golden/bin/python tests/golden/gen_envs.py            # writes tests/golden/envs.json

Every environment is built with `gymnasium.make`, so the `TimeLimit` wrapper's truncation is part of the
record. numpy's PCG64 cannot be reproduced on the Rust side, so each episode stores its start state
(`env.unwrapped.state`, or `env.unwrapped.s` for FrozenLake) and the actions taken; the Rust test places its
environment in that state and replays the actions. Actions come from a seeded numpy generator or from simple
controllers evaluated here on the returned observation (recorded, so Rust need not re-derive them), chosen so
the record covers termination by angle, by cart position, by the Acrobot's height, by hole and goal, and
truncation by the time limit.

Pendulum-v1's actions are floats, recorded as given (before Gymnasium clips them to [-2, 2]) and also as bit
patterns. Its arithmetic on the torque happens in the action array's dtype (NumPy 2 promotes `0.001 * u**2`
and `3.0 * u` to float32 for a float32 action), so each episode says which dtype it passed: the float64
episodes are replayed by the Rust side in f64, the float32 ones in f32.

For slippery FrozenLake only the transition table `env.unwrapped.P` is recorded: sampled slips come from
numpy's generator and cannot be replayed, but the probabilities must match exactly.

Floats are written by `json` as shortest round-trip decimals. Start states are also written as the IEEE-754
bit patterns of the float64 values, so the Rust side starts from exactly Gymnasium's state whatever its JSON
float parser does with the last bit.
"""

import json
import platform
import struct
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

OUT = Path(__file__).resolve().parent / "envs.json"


def f64_bits(values):
    """IEEE-754 bit patterns of float64 values, as unsigned integers."""
    return [struct.unpack("<Q", struct.pack("<d", float(v)))[0] for v in values]


def linear_controller(gains):
    """Push right (1) when gains · observation > 0: a hand-tuned balancing (or drifting) CartPole policy."""
    gains = np.asarray(gains, dtype=np.float64)
    return lambda obs, rng: int(np.dot(gains, np.asarray(obs, dtype=np.float64)) > 0.0)


def random_policy(n_actions):
    return lambda obs, rng: int(rng.integers(n_actions))


def epsilon(policy, eps, n_actions):
    """`policy`, but a uniformly random action with probability `eps`."""

    def act(obs, rng):
        if rng.random() < eps:
            return int(rng.integers(n_actions))
        return policy(obs, rng)

    return act


def constant(action):
    return lambda obs, rng: action


def scripted(actions):
    """A fixed action list (for FrozenLake paths), repeated if the episode outlasts it."""
    state = {"t": 0}

    def act(obs, rng):
        a = actions[state["t"] % len(actions)]
        state["t"] += 1
        return a

    return act


def acrobot_pump(obs, rng):
    """Torque along the second joint's velocity: pumps energy in and swings the tip up within ~150 steps."""
    return 2 if obs[5] > 0.0 else 0


def pendulum_swing_up(obs, rng):
    """Pumps energy E = θ̇²/2 + 15(cos θ − 1) towards the upright's 0, then balances with a PD law near the top
    (whose torque may exceed 2 and is clipped by Gymnasium)."""
    c, s, w = (float(v) for v in obs)
    if c > 0.85:
        return -(12.0 * float(np.arctan2(s, c)) + 2.5 * w)
    energy = 0.5 * w * w + 15.0 * (c - 1.0)
    return float(np.clip(-0.5 * energy * w, -2.0, 2.0)) if abs(w) > 1e-3 else 1.0


def pendulum_bang_bang(obs, rng):
    """Torque 3 (clipped to 2) along the angular velocity: spins faster and faster, into the ±8 speed bound."""
    return 3.0 if obs[2] >= 0.0 else -3.0


def uniform_policy(low, high):
    return lambda obs, rng: float(rng.uniform(low, high))


def record_continuous(env_id, episodes, action_dtype=False):
    """Classic control: float64 unwrapped state and float32 observation after every step. CartPole and Acrobot
    take the policy's integer action; with `action_dtype` (Pendulum) the policy's float is wrapped in an array
    of the episode's `action_dtype`, and the actions are also recorded as float64 bit patterns."""
    env = gym.make(env_id)
    out = []
    for ep in episodes:
        dtype = np.dtype(ep["action_dtype"]) if action_dtype else None
        obs, _ = env.reset(seed=ep["seed"])
        start = np.asarray(env.unwrapped.state, dtype=np.float64)
        reset_obs = [float(v) for v in obs]
        rng = np.random.default_rng(ep["action_seed"])
        policy = ep["policy"]
        actions, states, observations, rewards, terminated, truncated = [], [], [], [], [], []
        while True:
            a = policy(obs, rng)
            if dtype is not None:
                a = np.array([a], dtype=dtype)
            obs, r, te, tr, _ = env.step(a)
            actions.append(float(a[0]) if dtype is not None else a)
            states.append(np.asarray(env.unwrapped.state, dtype=np.float64).tolist())
            observations.append([float(v) for v in obs])
            rewards.append(float(r))
            terminated.append(bool(te))
            truncated.append(bool(tr))
            if te or tr:
                break
        record = {"description": ep["description"], "reset_seed": ep["seed"]}
        if dtype is not None:
            record["action_dtype"] = dtype.name
        record.update({"start_state": start.tolist(), "start_state_bits": f64_bits(start), "reset_obs": reset_obs})
        record["actions"] = actions
        if dtype is not None:
            record["action_bits"] = f64_bits(actions)
        record.update(
            {
                "states": states,
                "observations": observations,
                "rewards": rewards,
                "terminated": terminated,
                "truncated": truncated,
            }
        )
        out.append(record)
    env.close()
    return {"env": env_id, "max_episode_steps": env.spec.max_episode_steps, "episodes": out}


def record_lake(env_id, episodes):
    """Non-slippery FrozenLake: position after every step (the unwrapped `s` equals the observation)."""
    env = gym.make(env_id, is_slippery=False)
    out = []
    for ep in episodes:
        obs, _ = env.reset(seed=ep["seed"])
        if ep.get("start") is not None:
            env.unwrapped.s = ep["start"]
            obs = ep["start"]
        start = int(env.unwrapped.s)
        rng = np.random.default_rng(ep["action_seed"])
        policy = ep["policy"]
        actions, states, observations, rewards, terminated, truncated = [], [], [], [], [], []
        while True:
            a = policy(obs, rng)
            obs, r, te, tr, _ = env.step(a)
            actions.append(a)
            states.append(int(env.unwrapped.s))
            observations.append(int(obs))
            rewards.append(float(r))
            terminated.append(bool(te))
            truncated.append(bool(tr))
            if te or tr:
                break
        out.append(
            {
                "description": ep["description"],
                "reset_seed": ep["seed"],
                "start_state": start,
                "actions": actions,
                "states": states,
                "observations": observations,
                "rewards": rewards,
                "terminated": terminated,
                "truncated": truncated,
            }
        )
    desc = [b"".join(row).decode() for row in env.unwrapped.desc]
    env.close()
    return {
        "env": env_id,
        "is_slippery": False,
        "map": desc,
        "max_episode_steps": env.spec.max_episode_steps,
        "episodes": out,
    }


def record_table(env_id):
    """Slippery FrozenLake: Gymnasium's transition table P[s][a] = [(prob, next, reward, terminated), ...]."""
    env = gym.make(env_id, is_slippery=True)
    u = env.unwrapped
    table = [
        [[[float(p), int(s2), float(r), bool(t)] for (p, s2, r, t) in u.P[s][a]] for a in range(u.action_space.n)]
        for s in range(u.observation_space.n)
    ]
    desc = [b"".join(row).decode() for row in u.desc]
    env.close()
    return {"env": env_id, "is_slippery": True, "map": desc, "P": table}


def main():
    balance = linear_controller([0.1, 0.5, 10.0, 2.0])
    # Keeps the pole up but lets the cart run off the track: terminates on |x| > 2.4 for seed 0.
    drift = linear_controller([-0.2, -0.3, 10.0, 2.0])

    cartpole_v0 = [
        {"description": "random actions", "seed": 0, "action_seed": 100, "policy": random_policy(2)},
        {"description": "random actions", "seed": 1, "action_seed": 101, "policy": random_policy(2)},
        {"description": "balancing controller, truncated at 200", "seed": 2, "action_seed": 102, "policy": balance},
        {"description": "controller with 30% random actions", "seed": 3, "action_seed": 103,
         "policy": epsilon(balance, 0.3, 2)},
        {"description": "always push right, pole falls", "seed": 4, "action_seed": 104, "policy": constant(1)},
    ]
    cartpole_v1 = [
        {"description": "random actions", "seed": 10, "action_seed": 110, "policy": random_policy(2)},
        {"description": "always push left, pole falls", "seed": 11, "action_seed": 111, "policy": constant(0)},
        {"description": "balancing controller, truncated at 500", "seed": 12, "action_seed": 112, "policy": balance},
        {"description": "drifting controller, cart leaves the track", "seed": 0, "action_seed": 113,
         "policy": drift},
        {"description": "controller with 30% random actions", "seed": 14, "action_seed": 114,
         "policy": epsilon(balance, 0.3, 2)},
    ]
    acrobot = [
        {"description": "random actions, truncated at 500", "seed": 0, "action_seed": 200, "policy": random_policy(3)},
        {"description": "random actions, truncated at 500", "seed": 1, "action_seed": 201, "policy": random_policy(3)},
        {"description": "energy pumping, terminates", "seed": 2, "action_seed": 202, "policy": acrobot_pump},
        {"description": "energy pumping, terminates", "seed": 3, "action_seed": 203, "policy": acrobot_pump},
        {"description": "energy pumping with 20% random actions", "seed": 4, "action_seed": 204,
         "policy": epsilon(acrobot_pump, 0.2, 3)},
    ]
    left, down, right, up = 0, 1, 2, 3
    lake_4x4 = [
        {"description": "random actions", "seed": 0, "action_seed": 300, "policy": random_policy(4)},
        {"description": "random actions", "seed": 1, "action_seed": 301, "policy": random_policy(4)},
        {"description": "random actions from position 10", "seed": 2, "action_seed": 302, "start": 10,
         "policy": random_policy(4)},
        {"description": "shortest path to the goal", "seed": 3, "action_seed": 303,
         "policy": scripted([down, down, right, right, down, right])},
        {"description": "into the wall until truncated at 100", "seed": 4, "action_seed": 304,
         "policy": constant(left)},
        {"description": "into the hole at 5", "seed": 5, "action_seed": 305, "policy": scripted([right, down])},
    ]
    lake_8x8 = [
        {"description": "random actions", "seed": 0, "action_seed": 400, "policy": random_policy(4)},
        {"description": "random actions", "seed": 1, "action_seed": 401, "policy": random_policy(4)},
        {"description": "random actions from position 36", "seed": 2, "action_seed": 402, "start": 36,
         "policy": random_policy(4)},
        {"description": "along the top and right edges to the goal", "seed": 3, "action_seed": 403,
         "policy": scripted([right] * 7 + [down] * 7)},
        {"description": "into the wall until truncated at 200", "seed": 4, "action_seed": 404, "policy": constant(up)},
    ]

    pendulum = [
        {"description": "random torque in [-3, 3]", "seed": 0, "action_seed": 500, "action_dtype": "float64",
         "policy": uniform_policy(-3.0, 3.0)},
        {"description": "swing-up and balance, reaching the speed bound", "seed": 0, "action_seed": 501,
         "action_dtype": "float64", "policy": pendulum_swing_up},
        {"description": "balance from near the top, clipped PD torque", "seed": 1, "action_seed": 502,
         "action_dtype": "float64", "policy": pendulum_swing_up},
        {"description": "constant maximum torque 2", "seed": 2, "action_seed": 503, "action_dtype": "float64",
         "policy": constant(2.0)},
        {"description": "bang-bang torque 3 along the velocity, spinning at the speed bound", "seed": 4,
         "action_seed": 504, "action_dtype": "float64", "policy": pendulum_bang_bang},
        {"description": "random float32 torque in [-3, 3]", "seed": 5, "action_seed": 505, "action_dtype": "float32",
         "policy": uniform_policy(-3.0, 3.0)},
        {"description": "float32 swing-up and balance", "seed": 7, "action_seed": 506, "action_dtype": "float32",
         "policy": pendulum_swing_up},
    ]

    golden = {
        "generator": "tests/golden/gen_envs.py",
        "versions": {
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
        "trajectories": [
            record_continuous("CartPole-v0", cartpole_v0),
            record_continuous("CartPole-v1", cartpole_v1),
            record_continuous("Acrobot-v1", acrobot),
            record_lake("FrozenLake-v1", lake_4x4),
            record_lake("FrozenLake8x8-v1", lake_8x8),
            record_continuous("Pendulum-v1", pendulum, action_dtype=True),
        ],
        "transition_tables": [record_table("FrozenLake-v1"), record_table("FrozenLake8x8-v1")],
    }
    text = json.dumps(golden, separators=(",", ":"))
    OUT.write_text(text + "\n")
    n_steps = sum(len(e["actions"]) for t in golden["trajectories"] for e in t["episodes"])
    print(f"wrote {OUT} ({len(text) / 1e6:.2f} MB, {n_steps} steps)", file=sys.stderr)
    for t in golden["trajectories"]:
        summary = [(len(e["actions"]), e["terminated"][-1], e["truncated"][-1]) for e in t["episodes"]]
        print(f"  {t['env']}: (steps, terminated, truncated) = {summary}", file=sys.stderr)


if __name__ == "__main__":
    main()
