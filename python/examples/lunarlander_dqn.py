"""DQN on Gymnasium's LunarLander-v3, from Python, in one file (CleanRL style).

Seed 004's agent: a multilayer perceptron 8 → 128 → 4 (ReLU) with experience replay (3 000 – 6 500
transitions), a target network and ε-greedy exploration, trained for 600 episodes; it reported a greedy test
average of −79.9 (max 287.5). ``--model vqc`` swaps in an 8-qubit re-uploading circuit (one qubit per
observation value, Z0Z1 / Z2Z3 / Z4Z5 / Z6Z7 for the four actions).

    python examples/lunarlander_dqn.py --episodes 600 --seed 0 --out examples/results/lunarlander-dqn-seed0
    python examples/lunarlander_dqn.py --model vqc --layers 5 --episodes 300

Writes to ``--out``: ``curve.csv`` (one row per training episode), ``checkpoint.json`` (``decohere eval``
reads it; ``decohere.Agent.load`` restores it) and ``summary.json`` (greedy test mean / std / max, the last
100 training episodes, wall time and environment steps per second).

Differences from seed 004: decohere has no learning-rate scheduler, so the rate is constant (``--lr``);
the replay memory is capped at 10 000 transitions and an MLP hidden layer at 128 units.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import decohere


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--env-id", default="LunarLander-v3")
    p.add_argument("--episodes", type=int, default=600, help="training episodes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="results directory (default: examples/results/lunarlander-dqn-<model>-seed<seed>)")
    p.add_argument("--log-every", type=int, default=20, help="print progress every this many episodes")
    p.add_argument("--eval-episodes", type=int, default=100, help="greedy test episodes after training")
    # The model.
    p.add_argument("--model", choices=("mlp", "vqc"), default="mlp")
    p.add_argument("--hidden", type=int, nargs="+", default=[128], help="MLP hidden widths (one or two, each <= 128)")
    p.add_argument("--activation", choices=("relu", "tanh"), default="relu", help="MLP nonlinearity")
    p.add_argument("--layers", type=int, default=5, help="VQC re-uploading layers (<= 10)")
    p.add_argument("--encoding", choices=("tanh", "arctan", "identity"), default="tanh", help="VQC input squashing")
    # DQN.
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (MLP; the VQC's theta and lambda)")
    p.add_argument("--lr-out", type=float, default=0.1, help="VQC only: learning rate of the output weights")
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--memory", type=int, default=6500, help="replay memory (seed 004: 3000, tuned 6500; <= 10000)")
    p.add_argument("--train-every", type=int, default=4, help="an update every this many environment steps")
    p.add_argument("--learning-starts", type=int, default=1000, help="transitions in memory before the first update")
    p.add_argument("--target-every", type=int, default=500, help="copy the online network to the target every N steps")
    p.add_argument("--tau", type=float, default=None, help="Polyak target updates with this tau instead of hard copies")
    p.add_argument("--eps-start", type=float, default=1.0)
    p.add_argument("--eps-floor", type=float, default=0.01)
    p.add_argument("--eps-decay", type=float, default=0.985, help="epsilon <- max(epsilon * decay, floor) per episode")
    p.add_argument("--loss", choices=("huber", "mse"), default="huber")
    p.add_argument("--double-dqn", action="store_true")
    p.add_argument("--clip-norm", type=float, default=None, help="clip the gradient to this L2 norm")
    return p.parse_args(argv)


def make_agent(env, args):
    if args.model == "mlp":
        model = {"kind": "mlp", "hidden": list(args.hidden), "activation": args.activation}
        rates = [args.lr] * 4
    else:
        n = env.observation_space.shape[0]  # one qubit per observation value: 8
        actions = env.action_space.n
        group = n // actions
        observables = ["".join(f"Z{q}" for q in range(a * group, (a + 1) * group)) for a in range(actions)]
        model = {"kind": "vqc", "layers": args.layers, "encoding": args.encoding, "observables": observables}
        rates = [args.lr, args.lr, args.lr_out, args.lr]  # groups λ, θ, w (the TFQ tutorial's split)
    target = {"polyak": {"tau": args.tau}} if args.tau is not None else {"hard": {"every": args.target_every}}
    return decohere.DQN(
        env,
        model=model,
        seed=args.seed,
        gamma=args.gamma,
        batch_size=args.batch_size,
        memory=args.memory,
        train_every=args.train_every,
        learning_starts=args.learning_starts,
        target=target,
        exploration={"multiplicative": {"start": args.eps_start, "floor": args.eps_floor, "decay": args.eps_decay}},
        loss=args.loss,
        double_dqn=args.double_dqn,
        adam={"learning_rates": rates, "amsgrad": False, "epsilon": 1e-8, "clip_norm": args.clip_norm},
    ), model


def main(argv=None):
    args = parse_args(argv)
    out = Path(args.out or Path(__file__).parent / "results" / f"lunarlander-dqn-{args.model}-seed{args.seed}")
    out.mkdir(parents=True, exist_ok=True)

    env = gym.make(args.env_id)
    agent, model = make_agent(env, args)
    print(f"{agent} on {args.env_id}: {model}, {agent.param_len} parameters", flush=True)

    rows, start = [], time.perf_counter()
    total_steps = 0

    def log(e: decohere.Episode):
        nonlocal total_steps
        total_steps += e.steps
        elapsed = time.perf_counter() - start
        rows.append({
            "episode": e.episode, "return": e.episode_return, "steps": e.steps, "total_steps": total_steps,
            "terminated": int(e.terminated), "epsilon": e.stats.get("epsilon", math.nan), "mean_loss": e.mean_loss,
            "wall_s": elapsed,
        })
        if e.episode % args.log_every == 0 or e.episode == args.episodes:
            recent = [r["return"] for r in rows[-args.log_every:]]
            print(
                f"episode {e.episode:4d}  return(last {len(recent)}) {np.mean(recent):8.1f}  max {np.max(recent):7.1f}  "
                f"epsilon {e.stats.get('epsilon', math.nan):.3f}  loss {e.mean_loss:7.3f}  steps {total_steps:7d}  "
                f"{total_steps / elapsed:6.0f} steps/s  {elapsed:6.0f} s",
                flush=True,
            )

    decohere.train(env, agent, args.episodes, log, seed=args.seed)
    train_s = time.perf_counter() - start

    eval_env = gym.make(args.env_id)
    t = time.perf_counter()
    test = np.asarray(decohere.evaluate(eval_env, agent, args.eval_episodes, seed=args.seed + 10_000))
    eval_s = time.perf_counter() - t

    train_returns = np.asarray([r["return"] for r in rows])
    summary = {
        "env": args.env_id,
        "algo": "dqn",
        "model": model,
        "params": agent.param_len,
        "seed": args.seed,
        "episodes": len(rows),
        "train_steps": total_steps,
        "train_wall_s": round(train_s, 2),
        "train_steps_per_s": round(total_steps / train_s, 1),
        "eval_wall_s": round(eval_s, 2),
        "wall_s": round(time.perf_counter() - start, 2),
        "train_last100_mean": float(train_returns[-100:].mean()),
        "train_max": float(train_returns.max()),
        "test_episodes": len(test),
        "test_mean": float(test.mean()),
        "test_std": float(test.std()),
        "test_max": float(test.max()),
        "test_min": float(test.min()),
        "test_solved_fraction": float((test >= 200).mean()),
        "seed004_dqn_test": {"mean": -79.9, "max": 287.5},
        "args": vars(args),
    }
    with open(out / "curve.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    agent.save(out / "checkpoint.json", metrics={k: summary[k] for k in ("test_mean", "test_std", "test_max")})
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(tmp, out / "summary.json")

    print(
        f"greedy test over {len(test)} episodes: {test.mean():.1f} ± {test.std():.1f} (max {test.max():.1f}, "
        f"{100 * summary['test_solved_fraction']:.0f}% >= 200); last-100 training mean {summary['train_last100_mean']:.1f}; "
        f"{total_steps} steps in {train_s:.0f} s ({summary['train_steps_per_s']:.0f} steps/s) -> {out}",
        flush=True,
    )
    return summary


if __name__ == "__main__":
    main()
