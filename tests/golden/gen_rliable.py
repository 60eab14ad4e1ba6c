"""Aggregate statistics of a committed sweep, computed by rliable (Agarwal et al. 2021), for
tests/tests/rliable_golden.rs to compare with decohere's own (std-runner/src/sweep/stats.rs).

Reads std-runner/docs/seed003-sweep-runs.jsonl (the seed-003 sweep's 1 100 cells) and writes, for every
summary row (task x estimator x placement x p x algo x model, over its seeds' mean evaluation returns):

- the interquartile mean (rliable.metrics.aggregate_iqm) with its 95 % stratified-bootstrap percentile
  interval (rliable.library.get_interval_estimates, 10 000 replicates);

and for the first quantum rows of each environment against every classical row of that environment, the
probability of improvement (rliable.metrics.probability_of_improvement) with its interval (independent
bootstrap of the two rows, 5 000 replicates: each replicate runs scipy's Mann-Whitney U).

Labels are formatted as decohere's summary formats them, so the test can match rows by name.

    python3.11 -m venv /tmp/venv-rl && /tmp/venv-rl/bin/pip install -r tests/golden/requirements-rliable.txt
    /tmp/venv-rl/bin/python tests/golden/gen_rliable.py > tests/golden/rliable.json

The bootstrap draws from a fixed numpy RandomState, so the output repeats byte for byte with the pinned
versions.
"""

import json
import sys
from collections import OrderedDict
from pathlib import Path

import numpy as np
from rliable import library as rly
from rliable import metrics

ROOT = Path(__file__).resolve().parents[2]
SOURCE = "std-runner/docs/seed003-sweep-runs.jsonl"
QUANTUM = {"vqc", "softmax-pqc", "hqc"}
IQM_REPS = 10_000
POI_REPS = 5_000
POI_QUANTUM_ROWS_PER_ENV = 3


def trim(x):
    """decohere's `trim`: four decimals, trailing zeros and point dropped."""
    return f"{x:.4f}".rstrip("0").rstrip(".")


def row_id(k):
    return (k["task"], k["estimator"], k["placement"], k["p"], k["algo"], k["model"])


def main():
    groups = OrderedDict()
    for line in (ROOT / SOURCE).read_text().splitlines():
        r = json.loads(line)
        groups.setdefault(row_id(r["key"]), []).append(r)

    rows = []
    for (task, est, place, p, algo, model), g in groups.items():
        x = np.array([[r["result"]["mean_return"]] for r in g])  # runs x 1 task
        point, ci = rly.get_interval_estimates(
            {"row": x},
            lambda s: np.array([metrics.aggregate_iqm(s)]),
            reps=IQM_REPS,
            random_state=np.random.RandomState(0),
        )
        rows.append(
            {
                "task": task,
                "estimator": est,
                "placement": place,
                "p": p,
                "algo": algo,
                "model": model,
                "seeds": len(g),
                "iqm": float(point["row"][0]),
                "ci": [float(ci["row"][0][0]), float(ci["row"][1][0])],
            }
        )
        print(f"row {len(rows)}/{len(groups)}", file=sys.stderr)

    def envs(g):
        return (g[0]["key"]["env"], g[0]["result"]["eval_env"])

    improvements = []
    taken = {}
    for qid, q in groups.items():
        if q[0]["key"]["model"] not in QUANTUM:
            continue
        env = envs(q)
        if taken.get(env, 0) >= POI_QUANTUM_ROWS_PER_ENV:
            continue
        taken[env] = taken.get(env, 0) + 1
        for cid, c in groups.items():
            if c[0]["key"]["model"] in QUANTUM or envs(c) != env:
                continue
            xq = np.array([[r["result"]["mean_return"]] for r in q])
            xc = np.array([[r["result"]["mean_return"]] for r in c])
            point, ci = rly.get_interval_estimates(
                {"pair": [xq, xc]},
                lambda a, b: np.array([metrics.probability_of_improvement(a, b)]),
                reps=POI_REPS,
                random_state=np.random.RandomState(0),
            )
            k, kc = q[0]["key"], c[0]["key"]
            improvements.append(
                {
                    "env": env[0] if env[0] == env[1] else f"{env[0]} → {env[1]}",
                    "quantum": f"{k['task']} {k['algo']} {k['model']} {k['estimator']} {k['placement']} "
                    f"p = {trim(k['p'] * 100)} %",
                    "classical": f"{kc['task']} {kc['algo']} {kc['model']}",
                    "p": float(point["pair"][0]),
                    "ci": [float(ci["pair"][0][0]), float(ci["pair"][1][0])],
                }
            )
        print(f"{qid}: {len(improvements)} pairs so far", file=sys.stderr)

    json.dump(
        {
            "source": SOURCE,
            "iqm_reps": IQM_REPS,
            "poi_reps": POI_REPS,
            "rows": rows,
            "improvements": improvements,
        },
        sys.stdout,
        indent=1,
        ensure_ascii=False,
    )
    print()


if __name__ == "__main__":
    main()
