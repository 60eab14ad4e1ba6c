#!/usr/bin/env python3
"""Compares two sweeps' runs.jsonl cell by cell: every result field must be equal, bit for bit.

    python3 tests/repro/compare_runs.py std-runner/docs/default-sweep-runs.jsonl results/default/runs.jsonl

Cells are matched by their key. Keys written by older versions are normalised first, so a results directory
from before the algorithm axis compares with a newer one: `agent` (which meant the model) is read as `model`,
and a missing `algo` is `dqn`. A result field only one side has (one added after the other was written, such as
`step_reward_median`) is not compared; the fields skipped are listed. Prints one line per difference and exits 1 if there is any, 0 otherwise.
Standard library only.
"""
import json
import sys


def normalise(key):
    key = dict(key)
    if "agent" in key and "model" not in key:
        key["model"] = key.pop("agent")
    key.setdefault("algo", "dqn")
    return json.dumps(key, sort_keys=True)


def load(path):
    cells = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if line.strip():
                row = json.loads(line)
                k = normalise(row["key"])
                if k in cells:
                    sys.exit(f"{path}:{n}: cell {k} appears twice")
                cells[k] = row["result"]
    return cells


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = load(sys.argv[1]), load(sys.argv[2])
    problems = [f"only in {sys.argv[1]}: {k}" for k in sorted(a.keys() - b.keys())]
    problems += [f"only in {sys.argv[2]}: {k}" for k in sorted(b.keys() - a.keys())]
    skipped = set()
    for k in sorted(a.keys() & b.keys()):
        ra, rb = a[k], b[k]
        skipped |= ra.keys() ^ rb.keys()
        for field in sorted(ra.keys() & rb.keys()):
            if ra[field] != rb[field]:
                problems.append(f"{k}: {field}: {ra[field]!r} != {rb[field]!r}")
    for p in problems:
        print(p)
    if skipped:
        print(f"not compared (on one side only): {', '.join(sorted(skipped))}")
    print(f"{len(a.keys() & b.keys())} cells compared, {len(problems)} differences")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
