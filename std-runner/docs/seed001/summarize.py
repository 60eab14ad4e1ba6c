#!/usr/bin/env python3
"""Seed 001's two metrics for each run under results/seed001/<preset>-seed<S>/ (written by run.sh; another
directory as the first argument): the mean return of the last 100 training episodes and the mean of the 100
greedy evaluation episodes after training, then per preset the mean over seeds with a 95 % t-interval.
Writes summary.md and summary.csv beside this script and copies each run's summary.json and curve.csv into
runs/ here, so the README's numbers have their raw files. Also draws curves.svg: per preset, the mean over
seeds of the trailing 100-episode mean return against environment steps (log scale: the presets' budgets
differ 100-fold), with the 95 % t-band over seeds. Runs under noise (`NOISE=P run.sh …`, directories
<preset>-p<P>-seed<S>) are tabulated again by noise level in summary.md's second table and noise.csv, with
the noiseless preset as p = 0, and drawn in noise.svg (both metrics against p, and the learning curves per
level). Standard library only."""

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
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228,
       11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093,
       20: 2.086, 25: 2.060, 30: 2.042, 40: 2.021, 60: 2.000, 120: 1.980}


def t95(df):
    """The quantile for df degrees of freedom, or for the nearest tabulated df below it (a wider interval)."""
    return T95[max(k for k in T95 if k <= df)] if df >= 1 else float("nan")


def interval(xs):
    m = statistics.fmean(xs)
    if len(xs) < 2:
        return m, float("nan")
    return m, t95(len(xs) - 1) * statistics.stdev(xs) / math.sqrt(len(xs))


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


def band_paths(b, x, y, colour, opacity):
    """The SVG of one band from `band`: the shaded interval, then the mean's line over it."""
    upper = " ".join(f"{x(g):.1f},{y(m + d):.1f}" for g, m, d in b)
    lower = " ".join(f"{x(g):.1f},{y(m - d):.1f}" for g, m, d in reversed(b))
    return [f'<polygon points="{upper} {lower}" fill="{colour}" fill-opacity="{opacity}" stroke="none"/>',
            f'<polyline points="{" ".join(f"{x(g):.1f},{y(m):.1f}" for g, m, _ in b)}" fill="none" stroke="{colour}" stroke-width="2"/>']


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
        parts += band_paths(b, x, y, c, 0.2)
        ly = top + 10 + 34 * i
        parts.append(f'<line x1="{w - right + 12}" y1="{ly}" x2="{w - right + 36}" y2="{ly}" stroke="{c}" stroke-width="3"/>')
        parts.append(f'<text x="{w - right + 42}" y="{ly + 4}">{preset.removeprefix("seed001-acrobot-")}</text>')
        parts.append(f'<text x="{w - right + 42}" y="{ly + 18}" fill="#555">{len(runs)} seeds</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def noise_level(preset):
    """(base preset, p) of a run group: `seed001-acrobot-vqc-p0.001` -> ("seed001-acrobot-vqc", 0.001)."""
    base, sep, p = preset.rpartition("-p")
    try:
        return (base, float(p)) if sep else (preset, None)
    except ValueError:
        return preset, None


def noise_svg(levels, commit):
    """Left: both metrics (mean and 95 % t-interval over seeds) against p; right: per level, the trailing
    100-episode mean return against environment steps, as in curves.svg but on a linear axis."""
    w, h, top, bottom = 980, 420, 30, 50
    lo_y, hi_y = -520.0, -50.0
    colours = ["#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#d62728", "#8c564b", "#17becf"]
    ps = [p for p, _ in levels]
    panel = [(70, 400), (480, 830)]

    def y(v):
        return top + (hi_y - min(max(v, lo_y), hi_y)) / (hi_y - lo_y) * (h - top - bottom)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
             f'<rect width="{w}" height="{h}" fill="white"/>',
             f'<text x="70" y="18">Seed 001\'s 8-layer VQC on Acrobot-v1 under per-moment depolarizing p, 600 episodes: mean over seeds, 95 % t (commit {commit})</text>']
    for left, right in panel:
        for v in range(-500, -49, 50):
            parts.append(f'<line x1="{left}" y1="{y(v):.1f}" x2="{right}" y2="{y(v):.1f}" stroke="#eee"/>')
            parts.append(f'<text x="{left - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{v}</text>')
    # Left panel: the metrics against p (evenly spaced levels, labelled in %).
    left, right = panel[0]
    x = {p: left + 20 + i * (right - left - 40) / max(1, len(ps) - 1) for i, p in enumerate(ps)}
    for p in ps:
        parts.append(f'<text x="{x[p]:.1f}" y="{h - bottom + 16}" text-anchor="middle">{100 * p:g}</text>')
    parts.append(f'<text x="{(left + right) / 2}" y="{h - 12}" text-anchor="middle">p (%)</text>')
    for k, (name, c, dx) in enumerate((("last 100 training episodes", "#1f77b4", -4), ("100 greedy episodes", "#d62728", 4))):
        pts = []
        for p, rs in levels:
            m, d = interval([r[k] for r in rs])
            d = 0.0 if math.isnan(d) else d
            pts.append((x[p] + dx, m))
            parts.append(f'<line x1="{x[p] + dx:.1f}" y1="{y(m - d):.1f}" x2="{x[p] + dx:.1f}" y2="{y(m + d):.1f}" stroke="{c}" stroke-width="2"/>')
        parts.append(f'<polyline points="{" ".join(f"{a:.1f},{y(b):.1f}" for a, b in pts)}" fill="none" stroke="{c}" stroke-width="2"/>')
        ly = h - bottom - 34 + 16 * k  # the legend sits low, where only a collapsed agent's returns lie
        parts.append(f'<line x1="{left + 10}" y1="{ly}" x2="{left + 30}" y2="{ly}" stroke="{c}" stroke-width="3"/>')
        parts.append(f'<text x="{left + 36}" y="{ly + 4}">{name}</text>')
    # Right panel: learning curves per level.
    left, right = panel[1]
    end = max(max(c[-1][0] for c in cs) for _, cs in ((p, [r[2] for r in rs]) for p, rs in levels))

    def xs(v):
        return left + v / end * (right - left)

    for t in range(0, int(end) + 1, 50_000):
        parts.append(f'<text x="{xs(t):.1f}" y="{h - bottom + 16}" text-anchor="middle">{t // 1000}k</text>')
    parts.append(f'<text x="{(left + right) / 2}" y="{h - 12}" text-anchor="middle">environment steps</text>')
    for i, (p, rs) in enumerate(levels):
        c = colours[i % len(colours)]
        b = band([r[2] for r in rs])
        if not b:
            continue
        parts += band_paths(b, xs, y, c, 0.12)
        parts.append(f'<line x1="{right + 12}" y1="{top + 10 + 20 * i}" x2="{right + 32}" y2="{top + 10 + 20 * i}" stroke="{c}" stroke-width="3"/>')
        parts.append(f'<text x="{right + 38}" y="{top + 14 + 20 * i}">p = {100 * p:g} % ({len(rs)})</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def paired(base, levels):
    """The noise effect seed by seed: each noisy run minus the same seed's noiseless run (the seeds' spread
    is larger than any effect of p, and pairing removes it), per level and pooled over the noisy levels
    (each seed's mean over the levels it has). Markdown lines, empty when no seed has both."""
    clean = {r[5]: r for r in dict(levels).get(0.0, [])}
    table = []
    pooled = {}
    for p, rs in levels:
        if p == 0.0:
            continue
        pairs = [(r[0] - clean[r[5]][0], r[1] - clean[r[5]][1]) for r in rs if r[5] in clean]
        for r in rs:
            if r[5] in clean:
                pooled.setdefault(r[5], []).append((r[0] - clean[r[5]][0], r[1] - clean[r[5]][1]))
        if pairs:
            table.append((f"{100 * p:g}", pairs))
    if not table:
        return []
    table.append(("all noisy levels, each seed's mean", [tuple(statistics.fmean(d[i] for d in ds) for i in (0, 1)) for ds in pooled.values()]))
    out = ["", f"The same, paired by seed: noisy run minus the same seed's noiseless run (`{base}`), mean over seeds with its 95 % t-interval; negative is worse under noise:", "",
           "| p (%) | seeds | Δ last 100 training episodes | worse in | Δ 100 greedy episodes | worse in |", "|---|---|---|---|---|---|"]
    for label, pairs in table:
        cells = []
        for i in (0, 1):
            m, h = interval([d[i] for d in pairs])
            cells += [f"{m:+.1f}" if math.isnan(h) else f"{m:+.1f} ± {h:.1f}", f"{sum(d[i] < 0 for d in pairs)} of {len(pairs)}"]
        out.append(f"| {label} | {len(pairs)} | " + " | ".join(cells) + " |")
    fits = [slope(levels, i) for i in (0, 1)]
    if all(f is not None for f in fits):
        (b0, h0, n, k), (b1, h1, _, _) = fits
        out += ["", f"Trend in p, within seeds (return = seed's own level + β·p, least squares over {n} runs of {k} seeds, "
                f"p = 0 included; β per 0.1 percentage point of p with its 95 % t-interval, {n - k - 1} degrees of freedom): "
                f"last 100 training episodes β = {b0:+.1f} ± {h0:.1f}, 100 greedy episodes β = {b1:+.1f} ± {h1:.1f}."]
    return out


def slope(levels, metric):
    """Least-squares slope of a metric against p (in units of 0.1 %) with a free intercept per seed — the within-seed trend,
    which the seeds' own spread does not enter — and its 95 % t half-width; None without enough runs. Only
    seeds with runs at two or more levels contribute."""
    by_seed = {}
    for p, rs in levels:
        for r in rs:
            by_seed.setdefault(r[5], []).append((1000 * p, r[metric]))
    by_seed = {s: v for s, v in by_seed.items() if len({p for p, _ in v}) > 1}
    n = sum(len(v) for v in by_seed.values())
    k = len(by_seed)
    if n - k - 1 < 1:
        return None
    sxx = sxy = 0.0
    for v in by_seed.values():
        pm, ym = statistics.fmean(p for p, _ in v), statistics.fmean(y for _, y in v)
        sxx += sum((p - pm) ** 2 for p, _ in v)
        sxy += sum((p - pm) * (y - ym) for p, y in v)
    beta = sxy / sxx
    sse = 0.0
    for v in by_seed.values():
        pm, ym = statistics.fmean(p for p, _ in v), statistics.fmean(y for _, y in v)
        sse += sum((y - ym - beta * (p - pm)) ** 2 for p, y in v)
    se = math.sqrt(sse / (n - k - 1) / sxx)
    return beta, t95(n - k - 1) * se, n, k


def main():
    runs = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parents[2] / "results" / "seed001"
    rows, curves = {}, {}
    for run in sorted(runs.glob("*-seed*"), key=lambda p: (p.name.rsplit("-seed", 1)[0], int(p.name.rsplit("-seed", 1)[1]))):
        if not (run / "summary.json").exists():  # still training (or killed): its summary is written last
            print(f"skipping {run}: no summary.json yet", file=sys.stderr)
            continue
        kept = HERE / "runs" / run.name
        if kept.resolve() != run.resolve():  # re-summarising the committed runs/ itself copies nothing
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
            (statistics.fmean(returns[-100:]), summary["eval"]["mean_return"], len(curve), steps, summary["wall_seconds"],
             int(run.name.rsplit("-seed", 1)[1]))
        )
    noisy = {k for k in rows if noise_level(k)[1] is not None}
    lines = [
        "| preset | seeds | training episodes | env steps | last 100 training episodes: mean return | 100 greedy episodes: mean return | wall s per run (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    out = [["preset", "seeds", "episodes", "steps", "last100_mean", "last100_ci95", "greedy_mean", "greedy_ci95", "wall_median_s"]]
    for preset, rs in rows.items():
        if preset in noisy:
            continue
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
    # The noise study: per base preset, its noiseless runs as p = 0 and each level's runs.
    noise_lines, noise_out, svgs, paired_lines = [], [], {}, []
    for base in sorted({noise_level(k)[0] for k in noisy}):
        levels = [(0.0, [r + (c,) for r, c in zip(rows.get(base, []), curves.get(base, []))])]
        levels += sorted((noise_level(k)[1], [r + (c,) for r, c in zip(rows[k], curves[k])]) for k in noisy if noise_level(k)[0] == base)
        levels = [(p, rs) for p, rs in levels if rs]
        if not noise_lines:
            noise_lines = ["", f"Under per-moment depolarizing noise of probability p (`NOISE=P run.sh PRESET SEEDS`, exact density-matrix estimator; p = 0 is the noiseless preset's runs above):", "",
                           "| preset | p (%) | seeds | env steps (median) | last 100 training episodes: mean return | 100 greedy episodes: mean return | runs whose greedy policy never swings up (−500) | wall s per run (median) |",
                           "|---|---|---|---|---|---|---|---|"]
            noise_out = [["preset", "p", "seeds", "steps", "last100_mean", "last100_ci95", "greedy_mean", "greedy_ci95", "greedy_stuck_at_minus500", "wall_median_s"]]
        for p, rs in levels:
            last, lci = interval([r[0] for r in rs])
            greedy, gci = interval([r[1] for r in rs])
            steps = statistics.median(r[3] for r in rs)
            wall = statistics.median(r[4] for r in rs)
            stuck = sum(r[1] <= -499.5 for r in rs)
            pm = lambda m, h: f"{m:.1f}" if math.isnan(h) else f"{m:.1f} ± {h:.1f}"  # one seed: no interval
            noise_lines.append(f"| `{base}` | {100 * p:g} | {len(rs)} | {steps:.0f} | {pm(last, lci)} | {pm(greedy, gci)} | {stuck} of {len(rs)} | {wall:.1f} |")
            noise_out.append([base, p, len(rs), steps, f"{last:.3f}", f"{lci:.3f}", f"{greedy:.3f}", f"{gci:.3f}", stuck, f"{wall:.2f}"])
        svgs[base] = noise_svg([(p, [(r[0], r[1], r[6]) for r in rs]) for p, rs in levels], commit)
        paired_lines += paired(base, levels)
    noise_lines += paired_lines
    (HERE / "summary.md").write_text("\n".join(head + lines + noise_lines) + "\n")
    (HERE / "curves.svg").write_text(svg({k: v for k, v in curves.items() if k not in noisy}, commit))
    for base, text in svgs.items():
        (HERE / ("noise.svg" if len(svgs) == 1 else f"noise-{base}.svg")).write_text(text)
    with open(HERE / "summary.csv", "w", newline="") as f:
        csv.writer(f).writerows(out)
    if noise_out:
        with open(HERE / "noise.csv", "w", newline="") as f:
            csv.writer(f).writerows(noise_out)
    lines += noise_lines
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
