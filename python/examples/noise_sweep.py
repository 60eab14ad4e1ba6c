"""A noise sweep of one preset from Python: train the same agent at several depolarizing levels and seeds,
evaluate greedily, and print a table — what ``decohere sweep`` does for a whole grid, in a dozen lines.

    python python/examples/noise_sweep.py --preset seed003-frozenlake --noise 0 0.0015 0.003 --seeds 3

Training runs the Rust episode loop on decohere's own environment (:meth:`decohere.Agent.run_episode`), so each cell's
numbers are the CLI's bits: ``decohere train --preset P --noise p --seed s`` gives the same curve.
"""

import argparse
import time

import numpy as np

import decohere


def cell(preset: str, p: float, seed: int, episodes: int, eval_episodes: int):
    agent = decohere.Agent(preset=preset, seed=seed, noise=p)
    env = decohere.DecohereEnv(agent.env_name)
    for i in range(episodes):  # the CLI's training stream: seeded once, then each episode resets itself
        agent.run_episode(env, seed=decohere.env_seed(seed) if i == 0 else None)
    test = decohere.DecohereEnv(agent.env_name)
    returns = decohere.evaluate(test, agent, eval_episodes, seed=10_000 + seed)
    return float(np.mean(returns))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="seed003-frozenlake")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.0015, 0.003])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=None, help="default: the preset's budget")
    ap.add_argument("--eval-episodes", type=int, default=10)
    args = ap.parse_args()
    episodes = args.episodes or decohere.preset_config(args.preset)["episodes"]
    print(f"{args.preset}: {episodes} training episodes per cell, {args.eval_episodes} greedy test episodes")
    print(f"{'p':>8}  {'mean greedy return per seed':<40} mean")
    for p in args.noise:
        start = time.perf_counter()
        means = [cell(args.preset, p, s, episodes, args.eval_episodes) for s in range(args.seeds)]
        cells = " ".join(f"{m:7.2f}" for m in means)
        print(f"{p:8.4f}  {cells:<40} {np.mean(means):.3f}   ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
