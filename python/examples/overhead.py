"""What a call from Python costs: ``Model.expectations`` and ``Model.vjp`` on the benchmark circuit (the
tfq-tutorial VQC: 4 qubits, 5 layers, ⟨Z0Z1⟩ and ⟨Z2Z3⟩, depolarize(0.003) after every moment, exact density
matrix), batch 1 and 16, and one agent step (``act``) — to set beside ``decohere bench``'s in-Rust figures
(``forward_density_p0.003_f64``, ``forward_batch16_density_p0.003_f64``) and the peers' (tests/peers).

    python python/examples/overhead.py [--repeats 7] [--calls 2000]

Prints the median over ``--repeats`` runs of ``--calls`` calls each, in microseconds per call.
"""

import argparse
import json
import statistics
import time

import numpy as np

import decohere


def per_call(f, calls: int, repeats: int) -> float:
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            f()
        runs.append((time.perf_counter() - t) / calls * 1e6)
    return statistics.median(runs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--noise", type=float, default=0.003)
    args = ap.parse_args()
    m = decohere.Model({"kind": "vqc", "layers": 5}, 4, 2, noise=args.noise)
    p = m.init_params(0)
    rng = np.random.default_rng(0)
    x1, x16 = rng.normal(size=(1, 4)), rng.normal(size=(16, 4))
    d1, d16 = np.ones((1, 2)), np.ones((16, 2))
    agent = decohere.Agent("CartPole-v1", preset="tfq-tutorial", noise=args.noise)
    obs = x1[0]
    rows = {
        "expectations_batch1": per_call(lambda: m.expectations(p, x1), args.calls, args.repeats),
        "expectations_batch16": per_call(lambda: m.expectations(p, x16), args.calls // 8, args.repeats),
        "vjp_batch1": per_call(lambda: m.vjp(p, x1, d1), args.calls, args.repeats),
        "vjp_batch16": per_call(lambda: m.vjp(p, x16, d16), args.calls // 8, args.repeats),
        "agent_act_greedy": per_call(lambda: agent.act(obs, "greedy"), args.calls, args.repeats),
    }
    for k, v in rows.items():
        print(json.dumps({"metric": k, "unit": "us", "value": round(v, 3), "noise": args.noise,
                          "repeats": args.repeats}))


if __name__ == "__main__":
    main()
