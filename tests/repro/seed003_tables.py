#!/usr/bin/env python3
"""README's seed-003 tables from a `decohere sweep --preset seed003` run's runs.jsonl.

    python3 tests/repro/seed003_tables.py results/seed003/runs.jsonl
    python3 tests/repro/seed003_tables.py std-runner/docs/seed003-sweep-runs.jsonl   # the committed run

Prints (Markdown) the noiseless row-by-row table against seed 003 and the noise study. Solved % is over the
seeds of a cell, with a Wilson 95 % interval; for CartPole the "v0 criterion" is the training stop rule (10
greedy CartPole-v0 episodes averaging >= 190 within 1 000 episodes: `episodes_to_solve` is set) and "v1" is
the greedy evaluation on CartPole-v1 (100 episodes averaging >= 475: `solved`). Path lengths are the mean,
over the seeds that reached the goal, of their greedy path. Standard library only.
"""
import collections
import json
import math
import sys

Z = 1.959964


def wilson(k, n):
    if n == 0:
        return (0.0, 100.0)
    p = k / n
    denom = 1 + Z * Z / n
    centre = (p + Z * Z / (2 * n)) / denom
    half = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / denom
    return (100 * max(0.0, centre - half), 100 * min(1.0, centre + half))


def pct(k, n, ci=True):
    lo, hi = wilson(k, n)
    s = f"{100 * k / n:.0f}" if n else "–"
    return f"{s} ({lo:.0f}–{hi:.0f})" if ci else s


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    cells = collections.defaultdict(list)
    for line in open(sys.argv[1]):
        if line.strip():
            row = json.loads(line)
            k = row["key"]
            cells[(k["task"].split("@")[0], k["env"], round(k["p"] * 100, 4))].append(row["result"])

    def group(task, env, p=0.0):
        return cells.get((task, env, p), [])

    grids = ["GridWorld-4x4", "GridWorld-5x5", "GridWorld-6x6", "GridWorld-9x9", "GridWorld-12x12"]

    def solved(rs, ci=True):
        return pct(sum(r["solved"] for r in rs), len(rs), ci)

    def v0(rs, ci=True):
        return pct(sum(r["episodes_to_solve"] is not None for r in rs), len(rs), ci)

    print("Noiseless, row by row (solved %, Wilson 95 % interval):\n")
    print("| | FrozenLake | " + " | ".join(g.replace("GridWorld-", "GW ").replace("x", "×") for g in grids)
          + " | CartPole v0 criterion | CartPole v1 |")
    print("|---" * (len(grids) + 4) + "|")
    q = [solved(group("seed003-frozenlake", "FrozenLake-v1"))]
    q += [solved(group("seed003-gridworld", g)) for g in grids]
    cp = group("seed003-cartpole", "CartPole-v0")
    q += [v0(cp), solved(cp)]
    print("| quantum (ours) | " + " | ".join(q) + " |")
    c = [solved(group("seed003-frozenlake-mlp", "FrozenLake-v1"))]
    c += [solved(group("seed003-gridworld-mlp", g)) for g in grids]
    m1, m2 = group("seed003-cartpole-mlp", "CartPole-v0"), group("seed003-cartpole-mlp2", "CartPole-v0")
    c += [f"{v0(m1)}; 2-layer: {v0(m2, False)}", f"{solved(m1)}; 2-layer: {solved(m2, False)}"]
    print("| classical (ours) | " + " | ".join(c) + " |")
    paths = [
        sum(r["mean_success_length"] for r in rs if r["mean_success_length"] is not None)
        / max(1, sum(r["mean_success_length"] is not None for r in rs))
        for rs in [group("seed003-frozenlake", "FrozenLake-v1")] + [group("seed003-gridworld", g) for g in grids]
    ]
    print("\nGreedy paths of the solved quantum seeds: " + ", ".join(f"{x:.1f}" for x in paths))

    ps = sorted({p for (t, _, p) in cells if t == "seed003-frozenlake"})
    print("\nNoise study (solved %; GridWorlds: solved % / mean path; CartPole: v0 criterion % / v1 solved % /"
          " mean v1 return):\n")
    print("| env | " + " | ".join(f"p = {p:g}" if p == 0 else f"{p:g} %" for p in ps) + " |")
    print("|---" * (len(ps) + 1) + "|")
    print("| FrozenLake-v1 | " + " | ".join(solved(group("seed003-frozenlake", "FrozenLake-v1", p), False)
                                          for p in ps) + " |")
    for g in grids[:3]:
        out = []
        for p in ps:
            rs = group("seed003-gridworld", g, p)
            lens = [r["mean_success_length"] for r in rs if r["mean_success_length"] is not None]
            out.append(f"{solved(rs, False)} / {sum(lens) / len(lens):.1f}" if lens else solved(rs, False))
        print(f"| {g} | " + " | ".join(out) + " |")
    out = []
    for p in ps:
        rs = group("seed003-cartpole", "CartPole-v0", p)
        mean = sum(r["mean_return"] for r in rs) / max(1, len(rs))
        out.append(f"{v0(rs, False)} / {solved(rs, False)} / {mean:.0f}")
    print("| CartPole-v0 → v1 | " + " | ".join(out) + " |")


if __name__ == "__main__":
    main()
