"""Optuna tuning of a decohere agent's hyperparameters: ``python -m decohere.tune``.

::

    python -m decohere.tune --preset seed003-cartpole-mlp --trials 20 --storage sqlite:///study.db \\
        [--study-name S] [--episodes E] [--seeds 3] [--eval-episodes N] [--objective mean|seed004] \\
        [--lambda1 0.5 --lambda2 0.1] [--env GYM_ID] [--noise P] [--n-jobs 1] [--pruner median|none] \\
        [--report-every K] [--sampler-seed S] [--out best.json] [--quiet]

**A trial.** The trial's overrides (below) are laid over the preset's TrainConfig and one agent per tuning
seed is trained for ``--episodes`` episodes (default: the preset's ``episodes``; the preset's stop rule is
not applied, every trial trains the same budget). The agents train in lockstep, ``--report-every`` episodes
at a time (default: a tenth of the budget); after each block the mean training return of the block over
all seeds is reported to Optuna (``trial.report``, step = episodes trained so far) and the trial stops with
``optuna.TrialPruned`` when the pruner says so (``--pruner median``: Optuna's ``MedianPruner``, 5 startup
trials, no pruning in the first quarter of the budget; ``none``: never). When training ends each agent plays
``--eval-episodes`` greedy episodes (default: the preset's ``eval_episodes``) with
:func:`decohere.evaluate`, and the trial's value aggregates the per-seed mean greedy returns.

**Seeds.** Tuning seed ``k`` (``k = 0 … --seeds − 1``) is run seed ``1000 + k``: the agent's seed, the
training environment's seed ``decohere.env_seed(1000 + k)`` and the evaluation environment's seed (the one
``decohere train --seed 1000+k`` evaluates on), so a trial replays ``decohere train --seed 1000+k`` (without
its stop rule). Results are reported on seeds 0, 1, 2 …: the hyperparameters are never chosen on the seeds
they are later measured on.

**Objective and direction.**

- ``--objective mean`` (default): the study **maximises** the mean greedy return (the mean of the per-seed
  means); the intermediate values are the mean training returns as they are.
- ``--objective seed004``: the study **minimises** seed 004's ``−mean + λ₁·std − λ₂·min`` of the per-seed
  mean greedy returns (``std`` the population standard deviation over the seeds, ``min`` the worst seed;
  ``--lambda1`` default 0.5, ``--lambda2`` default 0.1): a high, steady return over seeds. The intermediate
  values are the negated mean training returns, so that the pruner, which follows the study's direction,
  prunes the trials that learn slowly in both cases.

Each finished trial keeps its per-seed means, mean, std and min as user attributes (``seed_means`` …).

**Search space** (:func:`search_space`; every range is built from the preset's own values, and a key is
searched only where the preset's configuration has it, so every override is one the preset accepts):

- every algorithm: the Adam learning rates, log-uniform over [r/10, 10·r] around the preset's rate r (at
  most 1): one ``lr`` for every group where the preset gives the model's groups one rate (an MLP always),
  else one ``lr_<group>`` per group (VQC and softmax-PQC: ``lr_lambda``, ``lr_theta``, ``lr_w``; HQC:
  ``lr_lambda``, ``lr_phi``, ``lr_theta``, ``lr_head``); ``gamma`` uniform over [min(0.8, γ), max(0.999, γ)].
- ``dqn``: ``batch_size`` from {8, 16, 32, 64, the preset's}; the target network's period ``target_every``
  (log-int over [every/5, 5·every]) or Polyak ``target_tau`` (log over [τ/10, min(1, 10·τ)]); the
  exploration's ``epsilon_decay`` per episode (over [min(0.9, d), max(0.999, d)]) or a linear schedule's
  ``epsilon_steps`` (log-int over [steps/5, 5·steps]); ``double_dqn`` (true/false).
- ``reinforce``: ``episodes_per_batch`` (int over [1, max(10, preset)]).
- ``a2c``: ``entropy`` (uniform over [0, max(0.05, 2·preset)]), ``critic_weight`` (over [0.1, 1]),
  ``episodes_per_update`` (int over [1, max(5, preset)]), ``clip_norm`` (log over [0.1, 5]) where the preset
  clips.
- ``ppo``: ``clip`` (over [0.1, 0.3]), ``epochs`` (int over [1, max(10, preset)]), ``entropy`` (over
  [0, max(0.02, 2·preset)]), ``critic_weight`` (over [0.1, 1]), ``gae_lambda`` (over [0.8, 1]; only without
  ``normalise_returns``, which needs λ = 1), the rollout's ``horizon_steps`` (from {steps/2, steps, 2·steps})
  or ``horizon_episodes`` (int over [1, max(4, preset)]).

**Resuming.** The study lives in ``--storage`` under ``--study-name`` (default ``PRESET-OBJECTIVE``, plus
``-ENV`` with ``--env``) and is opened with ``load_if_exists=True``: a run counts the trials already finished
(COMPLETE or PRUNED) and runs only the ones still missing up to ``--trials``; failed trials do not count and
are made up on the next run. The study records its settings (preset, objective, λs, episodes, seeds …) and
refuses to continue under other ones (give another ``--study-name``). With an RDB storage each running trial
keeps a heartbeat, so a trial whose worker was killed is marked failed and re-run with the same parameters
when the study next starts a trial.

**Parallel workers.** Start several processes on the same storage and study name; Optuna's storage hands
each its own trials and all of them stop once ``--trials`` trials have finished (a worker may finish the one
it is running, so the count can overshoot by one per worker)::

    for w in 1 2; do python -m decohere.tune --preset smoke --trials 20 --storage sqlite:///study.db & done; wait

SQLite suits a few workers on one machine; for many, use a server (``postgresql://…``, ``mysql://…``) or
Optuna's journal file (``--storage journal:study.log``). ``--n-jobs N`` runs N trials in threads of one
process (Optuna's ``n_jobs``); processes scale better, since the Python episode loop holds the GIL.

Bad input (an unknown preset, ``--trials`` < 1, an invalid storage URL …) ends with one line on stderr and
exit status 2; from Python, :func:`run_study` and :func:`objective` raise a one-line ``ValueError``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from typing import Optional

import numpy as np

TUNING_SEED_BASE = 1000
"""Tuning seed k is run seed ``TUNING_SEED_BASE + k``, apart from the evaluation seeds 0, 1, 2 …"""

# std-runner/src/seeds.rs's EVAL_ENV_SALT: the evaluation environment of `decohere train --seed s` is seeded
# with env_seed(s) ^ EVAL_ENV_SALT.

OBJECTIVES = ("mean", "seed004")
PRUNERS = ("median", "none")

# Each model kind's Adam parameter groups, in learning_rates order (decohere.Model(...).groups).
MODEL_GROUPS = {
    "vqc": ("lambda", "theta", "w"),
    "softmax-pqc": ("lambda", "theta", "w"),
    "hqc": ("lambda", "phi", "theta", "head"),
    "mlp": ("weights",),
}


def _one_line(e) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def tuning_seeds(n: int) -> list:
    """The run seeds of ``n`` tuning seeds: 1000, 1001, …"""
    return [TUNING_SEED_BASE + k for k in range(int(n))]


def eval_env_seed(seed: int) -> int:
    """The evaluation environment's seed of ``decohere train --seed seed``."""
    import decohere

    return decohere.eval_env_seed(int(seed))


def direction(objective: str) -> str:
    """The study's direction: ``maximize`` for ``mean``, ``minimize`` for ``seed004``."""
    _check_objective(objective)
    return "maximize" if objective == "mean" else "minimize"


def seed004_value(returns, lambda1: float = 0.5, lambda2: float = 0.1) -> float:
    """Seed 004's objective (lower is better): ``−mean + λ₁·std − λ₂·min`` of ``returns`` (``std`` with
    ddof 0)."""
    r = np.asarray(returns, dtype=np.float64).reshape(-1)
    if r.size == 0:
        raise ValueError("returns is empty: the seed004 objective needs at least one return")
    return float(-r.mean() + float(lambda1) * r.std() - float(lambda2) * r.min())


def objective_value(seed_means, objective: str = "mean", lambda1: float = 0.5, lambda2: float = 0.1) -> float:
    """A trial's value from its per-seed mean greedy returns: their mean (``mean``) or seed 004's objective."""
    _check_objective(objective)
    if objective == "mean":
        return float(np.mean(np.asarray(seed_means, dtype=np.float64)))
    return seed004_value(seed_means, lambda1, lambda2)


# --- the search space -------------------------------------------------------------------------------------


def _log(trial, name, value, low_factor=10.0, high_factor=10.0, cap=None):
    lo, hi = value / low_factor, value * high_factor
    if cap is not None:
        hi = min(hi, cap)
        lo = min(lo, hi)
    return trial.suggest_float(name, lo, hi, log=True)


def _learning_rates(trial, config: dict, adam: dict) -> Optional[list]:
    rates = adam.get("learning_rates")
    if not isinstance(rates, list) or not rates:
        return None
    rates = [float(r) for r in rates]
    groups = MODEL_GROUPS.get(config.get("model", {}).get("kind"))
    own = rates[: len(groups)] if groups else rates
    if len(set(own)) == 1 or groups is None:
        if own[0] <= 0:
            return None
        lr = _log(trial, "lr", own[0], cap=1.0)
        return [lr] * len(rates)  # as --lr: every group (and a Gaussian head's log-stds)
    new = list(rates)
    for i, group in enumerate(groups):
        if rates[i] > 0:
            new[i] = _log(trial, f"lr_{group}", rates[i], cap=1.0)
    return new


def _gamma(trial, g: float) -> float:
    return trial.suggest_float("gamma", min(0.8, g), max(0.999, g))


def _dqn(trial, sec: dict, out: dict) -> None:
    if "batch_size" in sec:
        cap = min(256, int(sec.get("memory", 256)))
        choices = sorted({c for c in (8, 16, 32, 64, int(sec["batch_size"])) if c <= cap})
        out["batch_size"] = trial.suggest_categorical("batch_size", choices)
    target = sec.get("target")
    if isinstance(target, dict) and "hard" in target:
        every = int(target["hard"]["every"])
        out["target"] = {"hard": {"every": trial.suggest_int("target_every", max(1, every // 5), every * 5, log=True)}}
    elif isinstance(target, dict) and "polyak" in target:
        out["target"] = {"polyak": {"tau": _log(trial, "target_tau", float(target["polyak"]["tau"]), cap=1.0)}}
    exploration = sec.get("exploration")
    if isinstance(exploration, dict) and "multiplicative" in exploration:
        d = float(exploration["multiplicative"]["decay"])
        decay = trial.suggest_float("epsilon_decay", min(0.9, d), max(0.999, d))
        out["exploration"] = {"multiplicative": {"decay": decay}}
    elif isinstance(exploration, dict) and "linear" in exploration:
        steps = max(1, int(exploration["linear"]["steps"]))
        n = trial.suggest_int("epsilon_steps", max(1, steps // 5), steps * 5, log=True)
        out["exploration"] = {"linear": {"steps": n}}
    if "double_dqn" in sec:
        out["double_dqn"] = trial.suggest_categorical("double_dqn", [False, True])


def _reinforce(trial, sec: dict, out: dict) -> None:
    if "episodes_per_batch" in sec:
        out["episodes_per_batch"] = trial.suggest_int("episodes_per_batch", 1, max(10, int(sec["episodes_per_batch"])))


def _weights(trial, sec: dict, out: dict, entropy_high: float) -> None:
    if "entropy" in sec:
        out["entropy"] = trial.suggest_float("entropy", 0.0, max(entropy_high, 2 * float(sec["entropy"])))
    if "critic_weight" in sec:
        c = float(sec["critic_weight"])
        out["critic_weight"] = trial.suggest_float("critic_weight", min(0.1, c), max(1.0, c))


def _a2c(trial, sec: dict, out: dict) -> None:
    _weights(trial, sec, out, 0.05)
    if "episodes_per_update" in sec:
        out["episodes_per_update"] = trial.suggest_int(
            "episodes_per_update", 1, max(5, int(sec["episodes_per_update"]))
        )
    clip = sec.get("adam", {}).get("clip_norm")
    if clip is not None:
        c = float(clip)
        out.setdefault("adam", {})["clip_norm"] = trial.suggest_float("clip_norm", min(0.1, c), max(5.0, c), log=True)


def _ppo(trial, sec: dict, out: dict) -> None:
    if "clip" in sec:
        c = float(sec["clip"])
        out["clip"] = trial.suggest_float("clip", min(0.1, c), max(0.3, c))
    if "epochs" in sec:
        out["epochs"] = trial.suggest_int("epochs", 1, max(10, int(sec["epochs"])))
    _weights(trial, sec, out, 0.02)
    if "gae_lambda" in sec and not sec.get("normalise_returns", False):
        g = float(sec["gae_lambda"])
        out["gae_lambda"] = trial.suggest_float("gae_lambda", min(0.8, g), 1.0)
    horizon = sec.get("horizon")
    if isinstance(horizon, dict) and "steps" in horizon:
        n, mb = int(horizon["steps"]), int(sec.get("minibatches", 1))
        choices = sorted({s for s in (n // 2, n, 2 * n) if s >= max(1, mb)})
        out["horizon"] = {"steps": trial.suggest_categorical("horizon_steps", choices)}
    elif isinstance(horizon, dict) and "episodes" in horizon:
        n = int(horizon["episodes"])
        out["horizon"] = {"episodes": trial.suggest_int("horizon_episodes", 1, max(4, n))}


# C51 shares DQN's replay-loop keys (batch, target, ε); its support stays fixed, as it sets the task's returns.
_ALGO_SPACES = {"dqn": _dqn, "reinforce": _reinforce, "a2c": _a2c, "ppo": _ppo, "c51": _dqn}


def search_space(trial, config: dict) -> dict:
    """Suggests one trial's hyperparameters for a preset's configuration (:func:`decohere.preset_config`);
    returns them as TrainConfig overrides (``{"dqn": {"gamma": …, "adam": {"learning_rates": […]}}}``) for
    ``decohere.Agent(..., config=overrides)``. The space is the module docstring's."""
    algo = config.get("algo")
    if algo not in _ALGO_SPACES or not isinstance(config.get(algo), dict):
        raise ValueError(f"config has algo {algo!r} without its section: allowed are {', '.join(_ALGO_SPACES)}")
    sec = config[algo]
    out: dict = {}
    adam = sec.get("adam")
    if isinstance(adam, dict):
        rates = _learning_rates(trial, config, adam)
        if rates is not None:
            out["adam"] = {"learning_rates": rates}
    if "gamma" in sec:
        out["gamma"] = _gamma(trial, float(sec["gamma"]))
    _ALGO_SPACES[algo](trial, sec, out)
    return {algo: out}


# --- one trial ----------------------------------------------------------------------------------------------


def _check_objective(objective) -> None:
    if objective not in OBJECTIVES:
        raise ValueError(f"objective {objective!r} is not known: allowed are {', '.join(OBJECTIVES)}")


def _positive(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise ValueError(f"{name} = {value!r}: give an integer >= 1")
    return int(value)


def _config(preset) -> dict:
    import decohere

    names = decohere.presets()
    if preset not in names:
        raise ValueError(f"preset {preset!r} is not known: allowed are {', '.join(names)}")
    return decohere.preset_config(preset)


def _settings(preset, episodes, seeds, objective, lambda1, lambda2, env, eval_episodes, report_every, noise):
    """Checks and completes one study's settings (what a trial needs, and what the study records)."""
    config = _config(preset)
    _check_objective(objective)
    episodes = _positive("episodes", config["episodes"] if episodes is None else episodes)
    eval_episodes = _positive("eval_episodes", config["eval_episodes"] if eval_episodes is None else eval_episodes)
    report_every = _positive("report_every", max(1, episodes // 10) if report_every is None else report_every)
    for name, lam in (("lambda1", lambda1), ("lambda2", lambda2)):
        if not isinstance(lam, (int, float)) or isinstance(lam, bool) or not math.isfinite(lam) or lam < 0:
            raise ValueError(f"{name} = {lam!r}: give a finite number >= 0")
    if noise is not None and (not isinstance(noise, (int, float)) or not 0.0 <= float(noise) <= 1.0):
        raise ValueError(f"noise = {noise!r}: give a probability in [0, 1]")
    if env is not None and (not isinstance(env, str) or not env):
        raise ValueError(f"env = {env!r}: give a Gymnasium id such as 'CartPole-v1'")
    return {
        "preset": preset, "episodes": episodes, "seeds": _positive("seeds", seeds), "objective": objective,
        "lambda1": float(lambda1), "lambda2": float(lambda2), "env": env, "eval_episodes": eval_episodes,
        "report_every": report_every, "noise": None if noise is None else float(noise),
    }


def _make_env(config: dict, env_id: Optional[str], evaluation: bool):
    if env_id is not None:
        import gymnasium as gym

        import decohere  # noqa: F401  (registers decohere/… ids)

        try:
            with warnings.catch_warnings():  # "decohere/CartPole-v0 is out of date": asked for, once per seed
                warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
                return gym.make(env_id)
        except Exception as e:  # gymnasium's NameNotFound, missing extras …
            raise ValueError(f"env {env_id!r}: {_one_line(e)}") from None
    from .envs import DecohereEnv

    name = (config.get("eval_env") or config["env"]) if evaluation else config["env"]
    return DecohereEnv(name)


def _agent(env, s: dict, overrides: dict, seed: int):
    import decohere

    return decohere.Agent(env, preset=s["preset"], config=overrides, noise=s["noise"], seed=seed)


def objective(
    trial,
    preset: str,
    *,
    episodes: Optional[int] = None,
    seeds: int = 3,
    objective: str = "mean",
    lambda1: float = 0.5,
    lambda2: float = 0.1,
    env: Optional[str] = None,
    eval_episodes: Optional[int] = None,
    report_every: Optional[int] = None,
    noise: Optional[float] = None,
) -> float:
    """One Optuna trial: suggests overrides (:func:`search_space`), trains one agent per tuning seed
    (1000 + k) with intermediate reports and pruning, and returns the objective of the per-seed mean greedy
    returns (``mean``: maximise; ``seed004``: minimise). ``env`` is a Gymnasium id to train on instead of
    the preset's environment."""
    import optuna

    import decohere

    s = _settings(preset, episodes, seeds, objective, lambda1, lambda2, env, eval_episodes, report_every, noise)
    config = decohere.preset_config(preset)
    overrides = search_space(trial, config)
    trial.set_user_attr("overrides", overrides)
    sign = 1.0 if s["objective"] == "mean" else -1.0
    runs = []
    for seed in tuning_seeds(s["seeds"]):
        train_env = _make_env(config, s["env"], evaluation=False)
        runs.append((seed, train_env, _agent(train_env, s, overrides, seed)))
    done = 0
    while done < s["episodes"]:
        n = min(s["report_every"], s["episodes"] - done)
        returns = []
        for seed, train_env, agent in runs:
            first = decohere.env_seed(seed) if done == 0 else None
            returns += [e.episode_return for e in decohere.train(train_env, agent, n, seed=first)]
        done += n
        trial.report(sign * float(np.mean(returns)), done)
        if done < s["episodes"] and trial.should_prune():
            raise optuna.TrialPruned(f"pruned after {done} episodes (mean training return {np.mean(returns):.4g})")
    means = []
    for seed, _, agent in runs:
        eval_env = _make_env(config, s["env"], evaluation=True)
        means.append(float(np.mean(decohere.evaluate(eval_env, agent, s["eval_episodes"], seed=eval_env_seed(seed)))))
    m = np.asarray(means)
    for key, value in (("seed_means", means), ("eval_mean", float(m.mean())), ("eval_std", float(m.std())),
                       ("eval_min", float(m.min()))):
        trial.set_user_attr(key, value)
    return objective_value(means, s["objective"], s["lambda1"], s["lambda2"])


_trial_objective = objective


# --- the study ----------------------------------------------------------------------------------------------


def _storage(url: Optional[str]):
    """An Optuna storage for ``url`` (None: in memory; ``journal:PATH``: a journal file; else an RDB URL)."""
    import optuna

    if url is None:
        return None
    if not isinstance(url, str) or not url:
        raise ValueError(f"storage {url!r}: give an RDB URL such as sqlite:///study.db or journal:PATH")
    if url.startswith("journal:"):
        from optuna.storages.journal import JournalFileBackend, JournalStorage

        path = url[len("journal:"):]
        parent = os.path.dirname(os.path.abspath(path)) if path else ""
        if not path or not os.path.isdir(parent):
            raise ValueError(f"storage {url!r}: give journal:PATH with PATH in an existing directory")
        return JournalStorage(JournalFileBackend(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.simplefilter("ignore", FutureWarning)
        try:
            from optuna.storages import RetryHeartbeatStaleTrialCallback

            retry = {"heartbeat_stale_trial_callback": RetryHeartbeatStaleTrialCallback(max_retry=2)}
        except ImportError:  # Optuna < 4.9
            from optuna.storages import RetryFailedTrialCallback

            retry = {"failed_trial_callback": RetryFailedTrialCallback(max_retry=2)}
        try:
            return optuna.storages.RDBStorage(url, heartbeat_interval=30, grace_period=120, **retry)
        except Exception as e:  # sqlalchemy's ArgumentError, OperationalError …
            raise ValueError(f"storage {url!r} cannot be opened: {_one_line(e)}") from None


def _finished(study) -> int:
    from optuna.trial import TrialState

    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)))


def _check_env(s: dict) -> None:
    """Builds one agent with the preset's own hyperparameters, so a bad env or noise fails before any trial."""
    import decohere

    config = decohere.preset_config(s["preset"])
    env = _make_env(config, s["env"], evaluation=False)
    try:
        _agent(env, s, {}, TUNING_SEED_BASE)
        if s["env"] is None and (config.get("eval_env") or config["env"]) != config["env"]:
            _make_env(config, None, evaluation=True)
    except ValueError as e:
        raise ValueError(_one_line(e)) from None


def run_study(
    preset: str,
    trials: int,
    storage: Optional[str] = None,
    study_name: Optional[str] = None,
    *,
    episodes: Optional[int] = None,
    seeds: int = 3,
    objective: str = "mean",
    lambda1: float = 0.5,
    lambda2: float = 0.1,
    env: Optional[str] = None,
    eval_episodes: Optional[int] = None,
    report_every: Optional[int] = None,
    noise: Optional[float] = None,
    n_jobs: int = 1,
    pruner: str = "median",
    sampler_seed: Optional[int] = None,
    out: Optional[str] = None,
    verbose: bool = True,
):
    """Creates or resumes the study ``study_name`` in ``storage`` and runs the trials still missing up to
    ``trials`` finished ones (COMPLETE or PRUNED); returns the ``optuna.Study``. ``out`` writes the best
    trial's parameters and overrides as JSON. Bad arguments raise a one-line ValueError."""
    import optuna

    s = _settings(preset, episodes, seeds, objective, lambda1, lambda2, env, eval_episodes, report_every, noise)
    trials = _positive("trials", trials)
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, (int, np.integer)) or (n_jobs < 1 and n_jobs != -1):
        raise ValueError(f"n_jobs = {n_jobs!r}: give an integer >= 1 (or -1 for one per CPU)")
    if pruner not in PRUNERS:
        raise ValueError(f"pruner {pruner!r} is not known: allowed are {', '.join(PRUNERS)}")
    if sampler_seed is not None and (isinstance(sampler_seed, bool) or not isinstance(sampler_seed, int)):
        raise ValueError(f"sampler_seed = {sampler_seed!r}: give an integer")
    if study_name is None:
        study_name = f"{preset}-{objective}" + (f"-{env}" if env else "")
    elif not isinstance(study_name, str) or not study_name:
        raise ValueError(f"study_name = {study_name!r}: give a non-empty name")
    if out is not None:
        parent = os.path.dirname(os.path.abspath(out))
        if not os.path.isdir(parent):
            raise ValueError(f"out {out!r}: the directory {parent} does not exist")
    _check_env(s)
    store = _storage(storage)
    want = direction(s["objective"])
    if not verbose:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(seed=sampler_seed, constant_liar=True)
    if pruner == "median":
        prune = optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=max(1, s["episodes"] // 4))
    else:
        prune = optuna.pruners.NopPruner()
    level = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(max(level, optuna.logging.WARNING))  # the line below says it, or an error does
    try:
        study = optuna.create_study(
            storage=store, study_name=study_name, direction=want, load_if_exists=True, sampler=sampler, pruner=prune,
        )
    except Exception as e:
        raise ValueError(f"storage {storage!r}: {_one_line(e)}") from None
    finally:
        optuna.logging.set_verbosity(level)
    has = " and ".join(d.name.lower() for d in study.directions)
    if has != want:
        raise ValueError(
            f"study {study_name!r} is to {has}, but objective {s['objective']} is to {want}: give another --study-name"
        )
    recorded = study.user_attrs.get("decohere_tune")
    if recorded is None:
        study.set_user_attr("decohere_tune", s)
    else:
        diff = [k for k in s if recorded.get(k) != s[k]]
        if diff:
            k = diff[0]
            raise ValueError(
                f"study {study_name!r} was created with {k} = {recorded.get(k)!r}, not {s[k]!r}: "
                "give another --study-name to tune under other settings"
            )
    before = _finished(study)
    missing = trials - before
    if verbose:
        print(f"study {study_name}: {before} finished trials, running {max(0, missing)} more (to {trials}); "
              f"{want} the {'mean greedy return' if s['objective'] == 'mean' else 'seed004 objective'}", flush=True)
    if missing > 0:
        from optuna.study import MaxTrialsCallback
        from optuna.trial import TrialState

        def run(trial):
            kw = {k: s[k] for k in s if k != "preset"}
            return _trial_objective(trial, s["preset"], **kw)

        study.optimize(
            run, n_trials=missing, n_jobs=int(n_jobs), catch=(ValueError, RuntimeError),
            callbacks=[MaxTrialsCallback(trials, states=(TrialState.COMPLETE, TrialState.PRUNED))],
        )
    if out is not None:
        _write_best(study, s, study_name, storage, out)
    return study


def best_summary(study) -> Optional[dict]:
    """The best trial's number, value, parameters and overrides (None before any trial completed)."""
    from optuna.trial import TrialState

    if not study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        return None
    best = study.best_trial
    return {
        "trial": best.number, "value": best.value, "params": best.params,
        "overrides": best.user_attrs.get("overrides"),
        **{k: best.user_attrs[k] for k in ("seed_means", "eval_mean", "eval_std", "eval_min") if k in best.user_attrs},
    }


def _write_best(study, s: dict, study_name: str, storage, out: str) -> None:
    import decohere

    best = best_summary(study)
    doc = {
        "study_name": study_name, "storage": storage, "direction": study.direction.name.lower(),
        "settings": s, "finished_trials": _finished(study), "best": best,
    }
    if best is not None:
        config = decohere.preset_config(s["preset"])
        from .agent import _merge

        _merge(config, best["overrides"] or {})
        doc["config"] = config
    tmp = f"{out}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    os.replace(tmp, out)


# --- the command line ---------------------------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message.splitlines()[0]}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="python -m decohere.tune",
        description="Optuna tuning of a decohere preset's hyperparameters (see the module docstring).",
    )
    p.add_argument("--preset", required=True, help="a decohere train preset (decohere.presets())")
    p.add_argument("--trials", type=int, required=True, help="finished trials the study should have")
    p.add_argument("--storage", required=True, help="sqlite:///study.db, postgresql://…, or journal:PATH")
    p.add_argument("--study-name", help="default PRESET-OBJECTIVE[-ENV]")
    p.add_argument("--episodes", type=int, help="training episodes per seed (default: the preset's)")
    p.add_argument("--seeds", type=int, default=3, help="tuning seeds (run seeds 1000, 1001, …; default 3)")
    p.add_argument("--eval-episodes", type=int, help="greedy episodes per seed (default: the preset's)")
    p.add_argument("--objective", default="mean", choices=OBJECTIVES,
                   help="mean: maximise the mean greedy return; seed004: minimise -mean + l1*std - l2*min")
    p.add_argument("--lambda1", type=float, default=0.5, help="seed004's std weight (default 0.5)")
    p.add_argument("--lambda2", type=float, default=0.1, help="seed004's min weight (default 0.1)")
    p.add_argument("--env", help="a Gymnasium id to train and evaluate on instead of the preset's env")
    p.add_argument("--noise", type=float, help="noise probability (default: the preset's)")
    p.add_argument("--report-every", type=int, help="episodes between reports to the pruner (default: 1/10)")
    p.add_argument("--n-jobs", type=int, default=1, help="trials in parallel threads of this process")
    p.add_argument("--pruner", default="median", choices=PRUNERS)
    p.add_argument("--sampler-seed", type=int, help="TPE sampler seed (give each parallel worker its own)")
    p.add_argument("--out", help="write the best parameters and overrides here as JSON")
    p.add_argument("--quiet", action="store_true", help="no per-trial log lines")
    return p


def main(argv=None) -> int:
    parser = _parser()
    a = parser.parse_args(argv)
    try:
        study = run_study(
            a.preset, a.trials, a.storage, a.study_name, episodes=a.episodes, seeds=a.seeds,
            objective=a.objective, lambda1=a.lambda1, lambda2=a.lambda2, env=a.env, eval_episodes=a.eval_episodes,
            report_every=a.report_every, noise=a.noise, n_jobs=a.n_jobs, pruner=a.pruner,
            sampler_seed=a.sampler_seed, out=a.out, verbose=not a.quiet,
        )
    except ValueError as e:
        parser.error(_one_line(e))
    best = best_summary(study)
    if best is None:
        print(f"no completed trial in study {study.study_name} ({_finished(study)} pruned)", file=sys.stderr)
        return 1
    print(f"best trial {best['trial']}: value {best['value']:.6g} ({study.direction.name.lower()}) "
          f"params {json.dumps(best['params'], sort_keys=True)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
