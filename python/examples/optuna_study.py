"""Tune a decohere DQN's learning rate, discount and exploration with Optuna, in one file (CleanRL style).

Run (a minute on two cores; run it again to resume the same study, or start several at once to share it):

    python examples/optuna_study.py --trials 10 --episodes 150 --storage sqlite:///cartpole-study.db

Each trial trains seed 003's 13-unit MLP baseline on ``gymnasium.make("decohere/CartPole-v1")`` for a few tuning
seeds (1000, 1001, …, apart from the seeds results are reported on), reports the mean training return every
``--report-every`` episodes so the median pruner can stop hopeless trials, and returns the mean greedy
return (Optuna maximises it). ``python -m decohere.tune`` is the full tool: every preset and algorithm, seed
004's objective, ``--out best.json``.
"""

import argparse
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import optuna

import decohere


@dataclass
class Args:
    preset: str = "seed003-cartpole-mlp"
    """the decohere preset whose hyperparameters are the starting point"""
    env_id: str = "decohere/CartPole-v1"
    """the Gymnasium environment (decohere's own or any other with a vector observation)"""
    trials: int = 10
    """finished trials the study should have (a re-run adds only the missing ones)"""
    episodes: int = 150
    """training episodes per seed and trial"""
    seeds: int = 2
    """tuning seeds per trial (run seeds 1000, 1001, …)"""
    eval_episodes: int = 20
    """greedy evaluation episodes per seed"""
    report_every: int = 25
    """episodes between intermediate reports to the pruner"""
    storage: str = "sqlite:///cartpole-study.db"
    """Optuna storage URL: the study lives (and resumes) here"""
    study_name: str = "example-cartpole-dqn"


def parse_args() -> Args:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name, default in vars(Args()).items():
        p.add_argument("--" + name.replace("_", "-"), type=type(default), default=default)
    return Args(**vars(p.parse_args()))


def objective(trial: optuna.Trial, args: Args) -> float:
    # The search space: one Adam learning rate for the MLP's weights, the discount, ε's decay per episode.
    lr = trial.suggest_float("lr", 1e-4, 1e-2, log=True)
    gamma = trial.suggest_float("gamma", 0.9, 0.999)
    decay = trial.suggest_float("epsilon_decay", 0.9, 0.999)
    overrides = {"dqn": {"adam": {"learning_rates": [lr] * 4}, "gamma": gamma,
                         "exploration": {"multiplicative": {"decay": decay}}}}

    runs = []
    for seed in range(1000, 1000 + args.seeds):
        env = gym.make(args.env_id)
        agent = decohere.Agent(env, preset=args.preset, config=overrides, seed=seed)
        runs.append((seed, env, agent))

    done = 0
    while done < args.episodes:
        n = min(args.report_every, args.episodes - done)
        returns = [e.episode_return for seed, env, agent in runs
                   for e in decohere.train(env, agent, n, seed=seed if done == 0 else None)]
        done += n
        trial.report(float(np.mean(returns)), done)
        if trial.should_prune():
            raise optuna.TrialPruned()

    # The value: mean greedy return over the seeds, on episodes seeded apart from training's.
    means = [np.mean(decohere.evaluate(gym.make(args.env_id), agent, args.eval_episodes, seed=seed + 10**6))
             for seed, _, agent in runs]
    return float(np.mean(means))


if __name__ == "__main__":
    args = parse_args()
    study = optuna.create_study(
        storage=args.storage, study_name=args.study_name, direction="maximize", load_if_exists=True,
        pruner=optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=args.report_every),
    )
    # Resume: run only the trials still missing (finished = complete or pruned).
    finished = study.get_trials(states=(optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED))
    study.optimize(lambda t: objective(t, args), n_trials=max(0, args.trials - len(finished)))
    print(f"best value {study.best_value:.4g} with {study.best_params}")
