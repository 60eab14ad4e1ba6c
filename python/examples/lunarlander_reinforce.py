"""REINFORCE on Gymnasium's LunarLander-v3 (or PPO on LunarLanderContinuous-v3), from Python, in one file.

Seed 004's policy-gradient agent: the same MLP as its DQN (8 → 128 → 4, softmax over the four actions),
Monte-Carlo returns, one episode per update, learning rate 0.001; it reported a greedy test average of −136.1
after 600 episodes. ``--continuous`` trains PPO with a Gaussian policy on the 2-dimensional continuous lander
(seed 004's PPO, a 3-layer 128-unit MLP, tested at −398.8); ``--algo ppo`` runs PPO on the discrete one.

    python examples/lunarlander_reinforce.py --episodes 600 --seed 0
    python examples/lunarlander_reinforce.py --continuous --episodes 600 --seed 0

Writes ``curve.csv``, ``checkpoint.json`` and ``summary.json`` to ``--out``, as ``lunarlander_dqn.py``; the
summary holds the greedy test (argmax / Gaussian mean) and the sampled one (the policy as trained), which for
REINFORCE differ a lot (seed 0: greedy −294, sampled −41).
decohere has no learning-rate scheduler, so seed 004's decaying rate is a constant ``--lr`` here. A
REINFORCE batch must fit the compiled rollout of 5 000 steps: LunarLander episodes last up to 1 000 steps, so
``--episodes-per-batch`` is at most 5.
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
    p.add_argument("--algo", choices=("reinforce", "ppo"), default="reinforce")
    p.add_argument("--continuous", action="store_true", help="PPO (Gaussian policy) on LunarLanderContinuous-v3")
    p.add_argument("--episodes", type=int, default=600)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="results directory (default: examples/results/lunarlander-<algo>-seed<seed>)")
    p.add_argument("--log-every", type=int, default=20)
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--hidden", type=int, nargs="+", default=None, help="MLP hidden widths (REINFORCE: 128; PPO: 128 128)")
    p.add_argument("--activation", choices=("relu", "tanh"), default=None, help="(REINFORCE: relu; PPO: tanh)")
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate (REINFORCE: 1e-3; PPO: 3e-4)")
    # REINFORCE.
    p.add_argument("--episodes-per-batch", type=int, default=1, help="REINFORCE: episodes per update (<= 5 here)")
    # PPO (CleanRL's continuous-control defaults).
    p.add_argument("--horizon", type=int, default=2048, help="PPO: steps per rollout (<= 5000)")
    p.add_argument("--epochs", type=int, default=10, help="PPO: passes over each rollout")
    p.add_argument("--minibatches", type=int, default=32)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--entropy", type=float, default=0.0)
    p.add_argument("--critic-weight", type=float, default=0.25, help="PPO: weight of the value loss (0.5 vf_coef)")
    p.add_argument("--clip-norm", type=float, default=0.5, help="PPO: gradient-norm clipping")
    args = p.parse_args(argv)
    if args.continuous:
        args.algo = "ppo"
    ppo = args.algo == "ppo"
    args.env_id = "LunarLanderContinuous-v3" if args.continuous else "LunarLander-v3"
    args.hidden = args.hidden or ([128, 128] if ppo else [128])
    args.activation = args.activation or ("tanh" if ppo else "relu")
    args.lr = args.lr if args.lr is not None else (3e-4 if ppo else 1e-3)
    return args


def make_agent(env, args):
    model = {"kind": "mlp", "hidden": list(args.hidden), "activation": args.activation}
    if args.algo == "reinforce":
        return decohere.REINFORCE(
            env, model=model, seed=args.seed,
            gamma=args.gamma, episodes_per_batch=args.episodes_per_batch, normalise_returns=True, baseline=False,
            adam={"learning_rates": [args.lr] * 4, "amsgrad": False, "epsilon": 1e-8, "clip_norm": None},
        ), model
    return decohere.PPO(
        env, model=model, seed=args.seed,
        gamma=args.gamma, gae_lambda=args.gae_lambda, horizon={"steps": args.horizon}, epochs=args.epochs,
        minibatches=args.minibatches, clip=args.clip, value_clip=None, normalise_advantages=True,
        critic_weight=args.critic_weight, entropy=args.entropy, log_std_init=0.0,
        adam={"learning_rates": [args.lr] * 4, "amsgrad": False, "epsilon": 1e-5, "clip_norm": args.clip_norm},
    ), model


def main(argv=None):
    args = parse_args(argv)
    tag = "ppo-continuous" if args.continuous else args.algo
    out = Path(args.out or Path(__file__).parent / "results" / f"lunarlander-{tag}-seed{args.seed}")
    out.mkdir(parents=True, exist_ok=True)

    env = gym.make(args.env_id)
    agent, model = make_agent(env, args)
    print(f"{agent} on {args.env_id}: {model}, {agent.param_len} parameters", flush=True)

    rows, start, total_steps = [], time.perf_counter(), 0

    def log(e: decohere.Episode):
        nonlocal total_steps
        total_steps += e.steps
        elapsed = time.perf_counter() - start
        rows.append({
            "episode": e.episode, "return": e.episode_return, "steps": e.steps, "total_steps": total_steps,
            "terminated": int(e.terminated), "mean_loss": e.mean_loss, "wall_s": elapsed,
        })
        if e.episode % args.log_every == 0 or e.episode == args.episodes:
            recent = [r["return"] for r in rows[-args.log_every:]]
            losses = [r["mean_loss"] for r in rows[-args.log_every:] if not math.isnan(r["mean_loss"])]
            loss = np.mean(losses) if losses else math.nan
            print(
                f"episode {e.episode:4d}  return(last {len(recent)}) {np.mean(recent):8.1f}  max {np.max(recent):7.1f}  "
                f"loss {loss:8.3f}  steps {total_steps:7d}  {total_steps / elapsed:6.0f} steps/s  {elapsed:6.0f} s",
                flush=True,
            )

    decohere.train(env, agent, args.episodes, log, seed=args.seed)
    train_s = time.perf_counter() - start

    eval_env = gym.make(args.env_id)
    t = time.perf_counter()
    test = np.asarray(decohere.evaluate(eval_env, agent, args.eval_episodes, seed=args.seed + 10_000))
    # A policy gradient's greedy (argmax / mean) policy is not the one it trained; the sampled one is.
    sampled = np.asarray(decohere.evaluate(eval_env, agent, args.eval_episodes, seed=args.seed + 20_000, mode="sample"))
    eval_s = time.perf_counter() - t

    train_returns = np.asarray([r["return"] for r in rows])
    summary = {
        "env": args.env_id,
        "algo": args.algo,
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
        "test_sample_mean": float(sampled.mean()),
        "test_sample_std": float(sampled.std()),
        "test_sample_max": float(sampled.max()),
        "seed004_test": {"reinforce": -136.1, "ppo_continuous": -398.8},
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
        f"{100 * summary['test_solved_fraction']:.0f}% >= 200); sampled {sampled.mean():.1f} ± {sampled.std():.1f} "
        f"(max {sampled.max():.1f}); last-100 training mean {summary['train_last100_mean']:.1f}; "
        f"{total_steps} steps in {train_s:.0f} s ({summary['train_steps_per_s']:.0f} steps/s) -> {out}",
        flush=True,
    )
    return summary


if __name__ == "__main__":
    main()
