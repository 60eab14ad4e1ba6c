"""Agents from Python: any decohere algorithm and model, on decohere's environments or any Gymnasium one."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from . import _native
from ._checks import observation
from .model import noise_json, precision_name

ALGOS = ("dqn", "reinforce", "a2c", "ppo", "c51")


def _space_of(space) -> tuple:
    """A Gymnasium action space as the native ``(kind, n, low, high)``; refuses what no agent can take."""
    import gymnasium as gym

    if isinstance(space, gym.spaces.Discrete):
        if int(space.start) != 0:
            raise ValueError(f"action space {space} starts at {space.start}: decohere's agents index actions from 0")
        return ("discrete", int(space.n), 0.0, 0.0)
    if isinstance(space, gym.spaces.Box):
        if len(space.shape) != 1:
            raise ValueError(f"action space {space} is not a vector: a continuous policy takes shape (dim,)")
        lo, hi = np.unique(space.low), np.unique(space.high)
        if len(lo) != 1 or len(hi) != 1:
            raise ValueError(f"action space {space} has per-dimension bounds: decohere takes one low and one high")
        return ("box", int(space.shape[0]), float(lo[0]), float(hi[0]))
    raise ValueError(f"action space {space} is not supported: allowed are Discrete(n) and Box(low, high, (dim,))")


def _inputs_of(space) -> int:
    import gymnasium as gym

    if isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
        return int(space.shape[0])
    if isinstance(space, gym.spaces.Discrete):
        raise ValueError(
            f"observation space {space} is discrete: wrap the env to give a vector (e.g. "
            "gymnasium.wrappers.DiscreteToBox... or decohere's own FrozenLake with its binary encoding)"
        )
    raise ValueError(f"observation space {space} is not a vector Box: decohere's models take shape (n,)")


def _registry_name(env) -> Optional[str]:
    """The decohere registry name of a decohere environment (through any Gymnasium wrappers), else None."""
    from .envs import DecohereEnv

    inner = getattr(env, "unwrapped", env)
    return inner.name if isinstance(inner, DecohereEnv) else None


class Agent:
    """A decohere agent: the Rust algorithm and model, driven from Python.

    ``env`` is a decohere environment name (``"CartPole-v1"``), a Gymnasium environment (its spaces fix the
    shapes) or None together with ``preset``. ``preset`` starts from a ``decohere train --preset``
    configuration; ``algo``, ``model`` (a model section dict), ``noise``, ``estimator``, ``precision``,
    ``seed`` and ``config`` (any further TrainConfig keys) override it, and the remaining keyword arguments
    are the algorithm's hyperparameters (``gamma``, ``batch_size``, ``adam={"lr": …}``…).

    Drive it with your own loop (``act``, ``observe``, ``end_episode``) or with :func:`decohere.train`.
    """

    def __init__(
        self,
        env=None,
        *,
        preset: Optional[str] = None,
        algo: Optional[str] = None,
        model: Optional[dict] = None,
        noise=None,
        estimator: Optional[str] = None,
        precision=None,
        seed: Optional[int] = None,
        config: Optional[dict] = None,
        _native_agent=None,
        **hyperparameters,
    ):
        if _native_agent is not None:
            self._a = _native_agent
            self._finish()
            return
        over = dict(config or {})
        if algo is not None:
            if algo not in ALGOS:
                raise ValueError(f"algo '{algo}' is not known: allowed are {', '.join(ALGOS)}")
            over["algo"] = algo
        if model is not None:
            if not isinstance(model, dict):
                raise ValueError(f"model = {model!r}: give a dict such as {{'kind': 'vqc', 'layers': 5}}")
            over["model"] = model
        if noise is not None:
            over["noise"] = json.loads(noise_json(noise))
        if estimator is not None:
            over["estimator"] = str(estimator)
        if precision is not None:
            over["precision"] = precision_name(precision)
        if seed is not None:
            over["seed"] = int(seed)
        if hyperparameters:
            section = over.get("algo") or (json.loads(_native.preset_config(preset))["algo"] if preset else "dqn")
            over.setdefault(section, {}).update(hyperparameters)
        inputs = space = None
        if isinstance(env, str):
            over["env"] = env
        elif env is not None:
            name = _registry_name(env)
            if name is not None:
                over["env"] = name
            else:
                inputs, space = _inputs_of(env.observation_space), _space_of(env.action_space)
                if preset is not None:
                    # A preset names its own env; the Gymnasium env's shapes replace it.
                    over["env"] = None
        if over.get("env", 0) is None:
            over.pop("env")
            base = json.loads(_native.preset_config(preset))
            base.pop("env")
            base.pop("eval_env", None)
            _merge(base, over)
            over, preset = base, None
        self._a = _native.Agent.from_config(json.dumps(over), preset, inputs, space)
        self._finish()

    def _finish(self):
        kind, n, low, high = self._a.action_space
        self.discrete = kind == "discrete"
        self.n_actions = n if self.discrete else 0
        self.action_dim = 0 if self.discrete else n

    @classmethod
    def load(cls, path, noise=None, estimator=None, precision=None, seed: int = 0) -> "Agent":
        """Restores a checkpoint (from ``decohere train``, :meth:`save`, or another tool)."""
        n = None if noise is None else noise_json(noise)
        p = None if precision is None else precision_name(precision)
        return cls(_native_agent=_native.Agent.load(str(path), n, estimator, p, int(seed)))

    # The step-by-step interface.
    def act(self, obs, mode: str = "train"):
        """An action for ``obs``: an int (discrete) or a float array (continuous). ``mode``: train (explore),
        greedy (best action) or sample (draw from the policy without learning)."""
        try:
            a = self._a.act(obs, mode)
        except TypeError:
            observation("obs", obs, self._a.inputs)  # raises the one-line ValueError naming the problem
            raise
        return a if self.discrete else np.asarray(a, dtype=np.float64)

    def _action(self, action):
        if not self.discrete:
            return np.asarray(action, dtype=np.float64).reshape(-1).tolist()
        if isinstance(action, np.ndarray):
            if action.shape != ():
                raise ValueError(f"action has shape {action.shape}: a discrete action is one integer")
            action = action.item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
            raise ValueError(f"action {action!r} is not an integer action index")
        return int(action)

    def _transition(self, obs, action, reward, next_obs):
        try:
            reward = float(reward)
        except (TypeError, ValueError):
            raise ValueError(f"reward {reward!r} is not a number") from None
        return self._action(action), reward

    def observe(self, obs, action, reward, next_obs, terminated, truncated=False) -> Optional[float]:
        """Records one transition; the loss if the algorithm updated now."""
        action, reward = self._transition(obs, action, reward, next_obs)
        try:
            return self._a.observe(obs, action, reward, next_obs, bool(terminated), bool(truncated))
        except TypeError:
            observation("obs", obs, self._a.inputs)
            observation("next_obs", next_obs, self._a.inputs)
            raise

    def observe_act(self, obs, action, reward, next_obs, terminated, truncated=False):
        """:meth:`observe`, then (unless the episode ended) :meth:`act` on ``next_obs`` in train mode, in one
        call into Rust: ``(loss, next_action or None)``."""
        action, reward = self._transition(obs, action, reward, next_obs)
        try:
            loss, a = self._a.observe_act(obs, action, reward, next_obs, bool(terminated), bool(truncated))
        except TypeError:
            observation("obs", obs, self._a.inputs)
            observation("next_obs", next_obs, self._a.inputs)
            raise
        if a is not None and not self.discrete:
            a = np.asarray(a, dtype=np.float64)
        return loss, a

    def run_episode(self, env, mode: str = "train", seed: Optional[int] = None) -> "Episode":
        """One whole episode on a decohere environment (:class:`decohere.DecohereEnv`) run in Rust —
        ``decohere train``'s own loop, with no Python per step. The episode starts with a reset; ``seed``
        first reseeds the environment's stream (``decohere.env_seed(s)`` gives the CLI's run with seed s).
        ``mode``: train or greedy."""
        inner = getattr(env, "unwrapped", env)
        native = getattr(inner, "native", None)
        if native is None:
            raise ValueError("run_episode runs on decohere's own environments; for others use decohere.train")
        if seed is not None:
            native.reseed(int(seed))
        ret, steps, terminated, loss, updates = self._a.run_episode(native, mode)
        return Episode(0, ret, steps, terminated, loss if updates else math.nan, self.stats)

    def end_episode(self) -> Optional[float]:
        """Closes a training episode (ε decay, episodic updates); the loss of an update it made."""
        return self._a.end_episode()

    # Queries.
    def outputs(self, obs) -> np.ndarray:
        """Q-values, π(·|obs), or a continuous policy's mean."""
        return np.asarray(self._a.outputs(observation("obs", obs, self._a.inputs)))

    def q_values(self, obs) -> np.ndarray:
        return self.outputs(obs)

    def expectations(self, obs) -> Optional[np.ndarray]:
        e = self._a.expectations(observation("obs", obs, self._a.inputs))
        return None if e is None else np.asarray(e)

    def value(self, obs) -> Optional[float]:
        return self._a.value(observation("obs", obs, self._a.inputs))

    @property
    def params(self) -> np.ndarray:
        return np.asarray(self._a.params())

    @params.setter
    def params(self, values) -> None:
        from ._checks import float_array

        self._a.set_params(float_array("params", values, 1).tolist())

    @property
    def stats(self) -> dict:
        return dict(self._a.stats())

    @property
    def steps(self) -> int:
        return self._a.steps

    @property
    def algo(self) -> str:
        return self._a.algo

    @property
    def param_len(self) -> int:
        return self._a.param_len

    @property
    def inputs(self) -> int:
        return self._a.inputs

    @property
    def env_name(self) -> Optional[str]:
        return self._a.env

    @property
    def config(self) -> Optional[dict]:
        c = self._a.config()
        return None if c is None else json.loads(c)

    def set_noise(self, noise) -> None:
        self._a.set_noise(noise_json(noise))

    def set_estimator(self, estimator: str) -> None:
        self._a.set_estimator(str(estimator))

    def save(self, path, metrics: Optional[dict] = None) -> None:
        """Writes a ``decohere-checkpoint/1`` file (atomically) that ``decohere eval`` reads."""
        self._a.save(str(path), None if metrics is None else json.dumps(metrics))

    def checkpoint(self, metrics: Optional[dict] = None) -> dict:
        return json.loads(self._a.checkpoint(None if metrics is None else json.dumps(metrics)))

    def __repr__(self) -> str:
        return f"decohere.Agent(algo={self.algo!r}, params={self.param_len}, env={self.env_name!r})"


def _merge(base: dict, over: dict) -> None:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _merge(base[k], v)
        else:
            base[k] = v


def DQN(env=None, **kwargs) -> Agent:
    """Deep Q-learning (the TFQ tutorial's loop); keyword arguments as :class:`Agent`."""
    return Agent(env, algo="dqn", **kwargs)


def REINFORCE(env=None, **kwargs) -> Agent:
    """REINFORCE over batches of whole episodes (the TFQ softmax-PQC tutorial, seed 002)."""
    return Agent(env, algo="reinforce", **kwargs)


def A2C(env=None, **kwargs) -> Agent:
    """Advantage actor-critic with Monte-Carlo returns (seed 002)."""
    return Agent(env, algo="a2c", **kwargs)


def PPO(env=None, **kwargs) -> Agent:
    """PPO with the clipped surrogate and GAE; discrete or Gaussian (Box) actions."""
    return Agent(env, algo="ppo", **kwargs)


def C51(env=None, **kwargs) -> Agent:
    """Categorical (distributional) DQN, 51 atoms on ``[v_min, v_max]`` (TF-Agents' C51, seed 001); an MLP
    gives the logits itself, a quantum model gets a dense categorical head on its expectations.
    ``prioritized={"alpha": 0.6, ...}`` (or ``{}`` for Schaul et al.'s values) turns on prioritized replay,
    as it does for :func:`DQN`."""
    return Agent(env, algo="c51", **kwargs)


@dataclass
class Episode:
    """One episode as :func:`train` and :func:`evaluate` report it."""

    episode: int
    episode_return: float
    steps: int
    terminated: bool
    mean_loss: float = math.nan
    stats: dict = field(default_factory=dict)


def _to_env_action(agent: Agent, action, env):
    if agent.discrete:
        return int(action)
    # A Gaussian policy samples outside the box; the environment gets the clipped action (as decohere's own
    # environments clip), the agent learns from the sample it drew.
    space = env.action_space
    return np.clip(np.asarray(action, dtype=space.dtype), space.low, space.high)


def run_episode(env, agent: Agent, mode: str = "train", seed: Optional[int] = None) -> Episode:
    """One episode of a Gymnasium environment: act, step, observe (when training), then end_episode — the
    order ``decohere train`` follows, so on a decohere environment the bits are the CLI's."""
    obs, _ = env.reset(seed=seed)
    ret, steps, losses = 0.0, 0, []
    action = agent.act(obs, mode)
    while True:
        next_obs, reward, terminated, truncated, _ = env.step(_to_env_action(agent, action, env))
        ret += float(reward)
        steps += 1
        if mode == "train":
            loss, next_action = agent.observe_act(obs, action, reward, next_obs, terminated, truncated)
            if loss is not None:
                losses.append(loss)
        elif not (terminated or truncated):
            next_action = agent.act(next_obs, mode)
        obs, action = next_obs, next_action if not (terminated or truncated) else None
        if terminated or truncated:
            break
    if mode == "train":
        loss = agent.end_episode()
        if loss is not None:
            losses.append(loss)
    mean = float(np.mean(losses)) if losses else math.nan
    return Episode(0, ret, steps, bool(terminated), mean, agent.stats)


def train(
    env,
    agent: Agent,
    episodes: int,
    callback: Optional[Callable[[Episode], Optional[bool]]] = None,
    seed: Optional[int] = None,
) -> list:
    """Trains ``agent`` on a Gymnasium environment for ``episodes`` episodes; ``callback(episode)`` runs after
    each and stops training by returning True. ``seed`` seeds the first reset. Returns the episodes."""
    if int(episodes) < 1:
        raise ValueError(f"episodes = {episodes}: train at least one episode")
    if not agent.discrete and not hasattr(env.action_space, "low"):
        raise ValueError("a continuous-action agent needs an environment with a Box action space")
    _check_fits(env, agent)
    curve = []
    for i in range(int(episodes)):
        e = run_episode(env, agent, "train", seed if i == 0 else None)
        e.episode = i + 1
        curve.append(e)
        if callback is not None and callback(e):
            break
    return curve


def evaluate(env, agent: Agent, episodes: int = 100, seed: Optional[int] = None, mode: str = "greedy") -> list:
    """Greedy (or sampled) episodes without learning; their returns."""
    _check_fits(env, agent)
    return [run_episode(env, agent, mode, seed if i == 0 else None).episode_return for i in range(int(episodes))]


def _check_fits(env, agent: Agent) -> None:
    space = _space_of(env.action_space)
    n = _inputs_of(env.observation_space)
    kind, size, _, _ = agent._a.action_space
    if n != agent.inputs or (space[0], space[1]) != (kind, size):
        raise ValueError(
            f"the environment (observation length {n}, action space {env.action_space}) does not fit the agent "
            f"(observation length {agent.inputs}, {kind} actions of size {size})"
        )
