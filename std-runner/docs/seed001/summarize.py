#!/usr/bin/env python3
"""Seed 001's two metrics for each run under results/seed001/<preset>-seed<S>/ (written by run.sh; another
directory as the first argument): the mean return of the last 100 training episodes and the mean of the 100
greedy evaluation episodes after training, then per preset the mean over seeds with a 95 % t-interval.
Writes summary.md and summary.csv beside this script and copies each run's summary.json and curve.csv into
runs/ here, so the README's numbers have their raw files. Standard library only."""

import csv
import json
import math
import pathlib
import shutil
import statistics
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
# Two-sided 95 % Student t quantiles by degrees of freedom.
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228}


def interval(xs):
    m = statistics.fmean(xs)
    if len(xs) < 2:
        return m, float("nan")
    return m, T95.get(len(xs) - 1, 1.96) * statistics.stdev(xs) / math.sqrt(len(xs))


def main():
    runs = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parents[2] / "results" / "seed001"
    rows = {}
    for run in sorted(runs.glob("*-seed*"), key=lambda p: (p.name.rsplit("-seed", 1)[0], int(p.name.rsplit("-seed", 1)[1]))):
        kept = HERE / "runs" / run.name
        kept.mkdir(parents=True, exist_ok=True)
        for f in ("summary.json", "curve.csv"):
            shutil.copy(run / f, kept / f)
        summary = json.loads((run / "summary.json").read_text())
        with open(run / "curve.csv") as f:
            curve = list(csv.DictReader(f))
        returns = [float(r["return"]) for r in curve]
        steps = sum(int(r["steps"]) for r in curve)
        preset = run.name.rsplit("-seed", 1)[0]
        rows.setdefault(preset, []).append(
            (statistics.fmean(returns[-100:]), summary["eval"]["mean_return"], len(curve), steps, summary["wall_seconds"])
        )
    lines = [
        "| preset | seeds | training episodes | env steps | last 100 training episodes: mean return | 100 greedy episodes: mean return | wall s per run (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    out = [["preset", "seeds", "episodes", "steps", "last100_mean", "last100_ci95", "greedy_mean", "greedy_ci95", "wall_median_s"]]
    for preset, rs in rows.items():
        last, lci = interval([r[0] for r in rs])
        greedy, gci = interval([r[1] for r in rs])
        eps = statistics.median(r[2] for r in rs)
        steps = statistics.median(r[3] for r in rs)
        wall = statistics.median(r[4] for r in rs)
        lines.append(
            f"| `{preset}` | {len(rs)} | {eps:.0f} | {steps:.0f} | {last:.1f} ± {lci:.1f} | {greedy:.1f} ± {gci:.1f} | {wall:.1f} |"
        )
        out.append([preset, len(rs), eps, steps, f"{last:.3f}", f"{lci:.3f}", f"{greedy:.3f}", f"{gci:.3f}", f"{wall:.2f}"])
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=HERE).stdout.strip()
    head = [f"Seed 001 runs (`std-runner/docs/seed001/run.sh PRESET SEEDS`), summarised by `summarize.py` at commit {commit}; ± is the 95 % t-interval over seeds; raw files in `runs/`.", ""]
    (HERE / "summary.md").write_text("\n".join(head + lines) + "\n")
    with open(HERE / "summary.csv", "w", newline="") as f:
        csv.writer(f).writerows(out)
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
