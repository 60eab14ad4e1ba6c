#!/usr/bin/env python3
"""Seed 001's two metrics for each run under results/seed001/<preset>-seed<S>/ (written by run.sh; another
directory as the first argument): the mean return of the last 100 training episodes and the mean of the 100
greedy evaluation episodes after training, then per preset the mean over seeds with a 95 % t-interval.
Writes summary.md and summary.csv beside this script and copies each run's summary.json and curve.csv into
runs/ here, so the README's numbers have their raw files. Also draws curves.svg: per preset, the mean over
seeds of the trailing 100-episode mean return against environment steps (log scale: the presets' budgets
differ 100-fold), with the 95 % t-band over seeds. Standard library only."""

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


def trailing(returns, steps, window=100):
    """(cumulative steps at each episode's end, mean return of the last `window` episodes up to it)."""
    out, total, acc = [], 0, 0.0
    for i, (r, n) in enumerate(zip(returns, steps)):
        total += n
        acc += r - (returns[i - window] if i >= window else 0.0)
        out.append((total, acc / min(i + 1, window)))
    return out


def band(runs, points=120):
    """Mean and 95 % t half-width over runs on a log-spaced step grid up to the shortest run's end (each run's
    value at a step: its trailing mean at the last episode ended by then)."""
    start = max(r[0][0] for r in runs)
    end = min(r[-1][0] for r in runs)
    if end <= start:
        return []
    grid = [start * (end / start) ** (k / (points - 1)) for k in range(points)]
    out = []
    for g in grid:
        vals = []
        for r in runs:
            lo, hi = 0, len(r) - 1
            while lo < hi:  # last episode with steps <= g
                mid = (lo + hi + 1) // 2
                lo, hi = (mid, hi) if r[mid][0] <= g else (lo, mid - 1)
            vals.append(r[lo][1])
        m, h = interval(vals)
        out.append((g, m, 0.0 if math.isnan(h) else h))
    return out


def svg(curves, commit):
    w, h, left, right, top, bottom = 760, 420, 70, 230, 30, 50
    lo_y, hi_y = -520.0, -50.0
    lo_x, hi_x = 1e3, 1e7
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]

    def x(v):
        return left + (math.log10(max(v, lo_x)) - math.log10(lo_x)) / (math.log10(hi_x) - math.log10(lo_x)) * (w - left - right)

    def y(v):
        return top + (hi_y - min(max(v, lo_y), hi_y)) / (hi_y - lo_y) * (h - top - bottom)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
             f'<rect width="{w}" height="{h}" fill="white"/>']
    for e in range(3, 8):
        parts.append(f'<line x1="{x(10**e):.1f}" y1="{top}" x2="{x(10**e):.1f}" y2="{h - bottom}" stroke="#ddd"/>')
        parts.append(f'<text x="{x(10**e):.1f}" y="{h - bottom + 16}" text-anchor="middle">1e{e}</text>')
    for v in range(-500, -49, 50):
        parts.append(f'<line x1="{left}" y1="{y(v):.1f}" x2="{w - right}" y2="{y(v):.1f}" stroke="#eee"/>')
        parts.append(f'<text x="{left - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{v}</text>')
    parts.append(f'<text x="{(left + w - right) / 2}" y="{h - 12}" text-anchor="middle">environment steps (log scale)</text>')
    parts.append(f'<text x="16" y="{(top + h - bottom) / 2}" text-anchor="middle" transform="rotate(-90 16 {(top + h - bottom) / 2})">mean return, last 100 episodes</text>')
    parts.append(f'<text x="{left}" y="18">Seed 001, Acrobot-v1: mean over seeds, 95 % t-band (commit {commit})</text>')
    for i, (preset, runs) in enumerate(curves.items()):
        c = colours[i % len(colours)]
        b = band(runs)
        if not b:
            continue
        upper = " ".join(f"{x(g):.1f},{y(m + d):.1f}" for g, m, d in b)
        lower = " ".join(f"{x(g):.1f},{y(m - d):.1f}" for g, m, d in reversed(b))
        parts.append(f'<polygon points="{upper} {lower}" fill="{c}" fill-opacity="0.2" stroke="none"/>')
        parts.append(f'<polyline points="{" ".join(f"{x(g):.1f},{y(m):.1f}" for g, m, _ in b)}" fill="none" stroke="{c}" stroke-width="2"/>')
        ly = top + 10 + 34 * i
        parts.append(f'<line x1="{w - right + 12}" y1="{ly}" x2="{w - right + 36}" y2="{ly}" stroke="{c}" stroke-width="3"/>')
        parts.append(f'<text x="{w - right + 42}" y="{ly + 4}">{preset.removeprefix("seed001-acrobot-")}</text>')
        parts.append(f'<text x="{w - right + 42}" y="{ly + 18}" fill="#555">{len(runs)} seeds</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def main():
    runs = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parents[2] / "results" / "seed001"
    rows, curves = {}, {}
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
        curves.setdefault(preset, []).append(trailing(returns, [int(r["steps"]) for r in curve]))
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
    (HERE / "curves.svg").write_text(svg(curves, commit))
    with open(HERE / "summary.csv", "w", newline="") as f:
        csv.writer(f).writerows(out)
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
