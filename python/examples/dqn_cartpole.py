"""DQN with decohere's VQC on Gymnasium's own CartPole-v1 — the TensorFlow Quantum tutorial, from Python.

    pip install ./python
    python python/examples/dqn_cartpole.py                 # noiseless, seed 1
    python python/examples/dqn_cartpole.py --noise 0.003   # depolarizing p = 0.3 % after every moment

The agent is the ``tfq-tutorial`` preset (4-qubit 5-layer re-uploading VQC, 94 parameters, exact expectations);
the environment and its reset stream are Gymnasium's. Training stops when the last 10 returns average 500 (the
tutorial's rule), then 100 greedy episodes are evaluated and a checkpoint is written that ``decohere eval``
reads. The tutorial says its TFQ version can take about 40 minutes.
"""

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np

import decohere


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--episodes", type=int, default=2000, help="budget; training stops earlier when solved")
    ap.add_argument("--noise", type=float, default=0.0, help="depolarizing probability per moment")
    ap.add_argument("--estimator", default="exact", help="exact, trajectories:N or shots:N")
    ap.add_argument("--out", default="results/python-dqn-cartpole")
    args = ap.parse_args()

    env = gym.make("CartPole-v1")
    agent = decohere.DQN(env, preset="tfq-tutorial", seed=args.seed, noise=args.noise, estimator=args.estimator)
    print(f"{agent}: {agent.param_len} parameters, noise p = {args.noise}, estimator {args.estimator}")

    returns, start = [], time.perf_counter()

    def progress(e: decohere.Episode) -> bool:
        returns.append(e.episode_return)
        mean10 = float(np.mean(returns[-10:]))
        if e.episode % 50 == 0:
            print(f"episode {e.episode:5d}  return {e.episode_return:6.1f}  mean of last 10 {mean10:6.1f}  "
                  f"epsilon {e.stats.get('epsilon', float('nan')):.3f}")
        return len(returns) >= 10 and mean10 >= 500

    curve = decohere.train(env, agent, args.episodes, callback=progress, seed=args.seed)
    seconds = time.perf_counter() - start
    solved = len(returns) >= 10 and np.mean(returns[-10:]) >= 500
    steps = sum(e.steps for e in curve)
    print(f"{'solved' if solved else 'not solved'} after {len(curve)} episodes ({steps} steps) in {seconds:.1f} s "
          f"= {steps / seconds:.0f} steps/s")

    test = decohere.evaluate(env, agent, 100, seed=10_000 + args.seed)
    print(f"100 greedy episodes: mean {np.mean(test):.1f} ± {np.std(test):.1f}, "
          f"{np.mean(np.asarray(test) >= 500):.0%} reach 500")

    os.makedirs(args.out, exist_ok=True)
    summary = {
        "episodes_to_solve": len(curve) if solved else None, "episodes_trained": len(curve), "steps": steps,
        "wall_seconds": seconds, "steps_per_second": steps / seconds, "eval_mean": float(np.mean(test)),
        "eval_std": float(np.std(test)), "args": vars(args),
    }
    agent.save(os.path.join(args.out, "checkpoint.json"), metrics=summary)
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    print(f"wrote {args.out}/checkpoint.json and summary.json")


if __name__ == "__main__":
    main()
