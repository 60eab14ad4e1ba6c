#!/usr/bin/env python3
"""Seed 001's three quantum studies (batch size, variational layers, variational learning rate), 10 seeds each,
beside what the thesis says of its one run per setting. Reads the sweep written by
`decohere sweep --config seed001-vqc-studies.toml --out DIR` (DIR/runs.jsonl and timings.jsonl; default
vqc-studies/ here, where the committed copy lives) and, for the setting the three studies share with the final
agent (8 layers, batch 32, rate 1e-4), the committed `seed001-acrobot-vqc` runs in runs/. Writes studies.md,
studies.csv and studies.svg beside itself. Standard library only; the statistics are summarize.py's."""

import csv
import json
import pathlib
import statistics
import subprocess
import sys

from summarize import band, band_paths, interval, trailing

HERE = pathlib.Path(__file__).resolve().parent

# (study, setting, sweep task or None for the committed preset runs, what the thesis says of its run).
ROWS = [
    ("batch size (10 layers, rate 1e-4)", "16", "seed001-vqc-batch16", "Fig. 6.7; batch size \"does not influence the learning stability that much\""),
    ("batch size (10 layers, rate 1e-4)", "32", "seed001-vqc-batch32", "\"not so stable\"; ≈ 3 h; its choice"),
    ("batch size (10 layers, rate 1e-4)", "64", "seed001-vqc-batch64", "\"the most stable\", the maximal score; ≈ 6 h"),
    ("variational layers (batch 32, rate 1e-4)", "6", "seed001-vqc-layers6", "last 100 episodes between −140 and −250"),
    ("variational layers (batch 32, rate 1e-4)", "8", None, "last 100 episodes between −140 and −200; its choice"),
    ("variational layers (batch 32, rate 1e-4)", "10", "seed001-vqc-batch32", "between −150 and −420 over episodes 200–400"),
    ("variational layers (batch 32, rate 1e-4)", "14", "seed001-vqc-layers14", "between −140 and −400 over episodes 400–500"),
    ("variational rate (8 layers, batch 32)", "0.95e-4", "seed001-vqc-lr9.5e-5", "between −250 and −180, slower to converge"),
    ("variational rate (8 layers, batch 32)", "1e-4", None, "≈ −175 ± 35 after ≈ 500 episodes; its choice"),
    ("variational rate (8 layers, batch 32)", "1.02e-4", "seed001-vqc-lr1.02e-4", "peaks at −250"),
    ("variational rate (8 layers, batch 32)", "1.05e-4", "seed001-vqc-lr1.05e-4", "peaks at −200"),
]
# Each study's reference setting for the paired differences: the thesis's choice.
CHOICE = {"batch size (10 layers, rate 1e-4)": "32", "variational layers (batch 32, rate 1e-4)": "8",
          "variational rate (8 layers, batch 32)": "1e-4"}
PRESET = "seed001-acrobot-vqc"


def moving_range(returns, window=10, last=100):
    """Min and max over the last `last` episodes of the `window`-episode moving average: the thesis's quantum
    figures smooth with a window of 10, and its text quotes the range the smoothed curve spans."""
    avg = [statistics.fmean(returns[i - window + 1:i + 1]) for i in range(window - 1, len(returns))]
    tail = avg[-(last - window + 1):]
    return min(tail), max(tail)


def load(sweep):
    """{task: {seed: (returns, greedy mean, params)}} from the sweep, {task: [wall s]} from its timings, and
    the preset's committed runs under the key None."""
    runs, walls = {}, {}
    for line in (sweep / "runs.jsonl").read_text().splitlines():
        d = json.loads(line)
        r = d["result"]
        runs.setdefault(d["key"]["task"], {})[d["key"]["seed"]] = (r["curve"], r["mean_return"], r["params"])
    for line in (sweep / "timings.jsonl").read_text().splitlines():
        d = json.loads(line)
        walls.setdefault(d["key"]["task"], []).append(d["wall_seconds"])
    for run in sorted((HERE / "runs").glob(f"{PRESET}-seed*")):
        with open(run / "curve.csv") as f:
            returns = [float(r["return"]) for r in csv.DictReader(f)]
        greedy = json.loads((run / "summary.json").read_text())["eval"]["mean_return"]
        runs.setdefault(None, {})[int(run.name.rsplit("-seed", 1)[1])] = (returns, greedy, 213)
    return runs, walls


def pm(m, h, sign=""):
    return f"{m:{sign}.1f}" if h != h else f"{m:{sign}.1f} ± {h:.1f}"  # h is NaN for one seed


def main():
    sweep = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "vqc-studies"
    runs, walls = load(sweep)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=HERE).stdout.strip()
    lines = [f"Seed 001's quantum studies, 600 episodes, noiseless, summarised by `studies.py` at commit {commit} from "
             f"`{sweep.name}/` (the sweep) and `runs/{PRESET}-seed*` (8 layers, batch 32, rate 1e-4). ± is the 95 % "
             "t-interval over seeds; Δ is the setting minus the study's choice (the thesis's), paired by seed; "
             "the range is the 10-episode moving average's over the last 100 training episodes (the thesis's "
             "smoothing), median over seeds of each seed's min and max; wall time is the sweep's per cell (one cell at a "
             "time beside other training on the 2 cores).", "",
             "| study | setting | parameters | seeds | last 100 training episodes | Δ vs choice | 100 greedy episodes | Δ vs choice | greedy −500 | range, last 100 | wall s per run (median) | seed 001 (one run) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    out = [["study", "setting", "params", "seeds", "last100_mean", "last100_ci95", "d_last100_mean", "d_last100_ci95",
            "greedy_mean", "greedy_ci95", "d_greedy_mean", "d_greedy_ci95", "greedy_stuck", "range_lo", "range_hi", "wall_median_s"]]
    curves = {}
    for study, setting, task, thesis in ROWS:
        rs = runs.get(task, {})
        if not rs:
            continue
        ref = runs.get(next(t for s, v, t, _ in ROWS if s == study and v == CHOICE[study]), {})
        last = {s: statistics.fmean(c[-100:]) for s, (c, _, _) in rs.items()}
        greedy = {s: g for s, (_, g, _) in rs.items()}
        ref_last = {s: statistics.fmean(c[-100:]) for s, (c, _, _) in ref.items()}
        ref_greedy = {s: g for s, (_, g, _) in ref.items()}
        common = sorted(set(rs) & set(ref))
        lm, lh = interval(list(last.values()))
        gm, gh = interval(list(greedy.values()))
        is_choice = setting == CHOICE[study]
        dl = interval([last[s] - ref_last[s] for s in common]) if common and not is_choice else (float("nan"),) * 2
        dg = interval([greedy[s] - ref_greedy[s] for s in common]) if common and not is_choice else (float("nan"),) * 2
        ranges = [moving_range(c) for c, _, _ in rs.values()]
        lo, hi = statistics.median(r[0] for r in ranges), statistics.median(r[1] for r in ranges)
        stuck = sum(g <= -499.5 for g in greedy.values())
        wall = f"{statistics.median(walls[task]):.1f}" if task in walls else "—"
        params = next(iter(rs.values()))[2]
        d = lambda m, h: "—" if m != m else pm(m, h, "+") + f" ({len(common)})"
        lines.append(f"| {study} | {setting} | {params} | {len(rs)} | {pm(lm, lh)} | {d(*dl)} | {pm(gm, gh)} | {d(*dg)} | "
                     f"{stuck} of {len(rs)} | {lo:.0f} to {hi:.0f} | {wall} | {thesis} |")
        out.append([study, setting, params, len(rs), f"{lm:.3f}", f"{lh:.3f}", f"{dl[0]:.3f}", f"{dl[1]:.3f}",
                    f"{gm:.3f}", f"{gh:.3f}", f"{dg[0]:.3f}", f"{dg[1]:.3f}", stuck, f"{lo:.1f}", f"{hi:.1f}", wall])
        # Trailing 100-episode mean against the episode (each episode counts 1, so band's grid is episodes).
        curves.setdefault(study, []).append((setting, [trailing(c, [1] * len(c)) for c, _, _ in rs.values()]))
    (HERE / "studies.md").write_text("\n".join(lines) + "\n")
    with open(HERE / "studies.csv", "w", newline="") as f:
        csv.writer(f).writerows(out)
    (HERE / "studies.svg").write_text(draw(curves, commit))
    print("\n".join(lines))


def draw(curves, commit):
    """One panel per study: per setting, the mean over seeds of the trailing 100-episode return against the
    episode, with its 95 % t-band."""
    pw, h, top, bottom, gap, left0 = 300, 400, 30, 50, 60, 60
    lo_y, hi_y = -520.0, -100.0
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]
    w = left0 + len(curves) * (pw + gap)

    def y(v):
        return top + (hi_y - min(max(v, lo_y), hi_y)) / (hi_y - lo_y) * (h - top - bottom)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
             f'<rect width="{w}" height="{h}" fill="white"/>',
             f'<text x="{left0}" y="18">Seed 001\'s quantum studies on Acrobot-v1, noiseless: trailing 100-episode mean return, mean over seeds, 95 % t-band (commit {commit})</text>']
    for k, (study, settings) in enumerate(curves.items()):
        left = left0 + k * (pw + gap)
        right = left + pw

        def x(v, left=left):
            return left + v / 600 * pw

        for v in range(-500, -99, 50):
            parts.append(f'<line x1="{left}" y1="{y(v):.1f}" x2="{right}" y2="{y(v):.1f}" stroke="#eee"/>')
            parts.append(f'<text x="{left - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{v}</text>')
        for t in range(0, 601, 100):
            parts.append(f'<text x="{x(t):.1f}" y="{h - bottom + 16}" text-anchor="middle">{t}</text>')
        parts.append(f'<text x="{(left + right) / 2}" y="{h - 12}" text-anchor="middle">episode — {study}</text>')
        for i, (setting, rs) in enumerate(settings):
            c = colours[i % len(colours)]
            b = [(g, m, d) for g, m, d in band(rs, points=150) if g >= 1]
            parts += band_paths(b, x, y, c, 0.12)
            ly = h - bottom - 12 - 16 * i  # low in the panel, where the curves have left by episode 100
            parts.append(f'<line x1="{right - 120}" y1="{ly}" x2="{right - 100}" y2="{ly}" stroke="{c}" stroke-width="3"/>')
            parts.append(f'<text x="{right - 94}" y="{ly + 4}">{setting} ({len(rs)})</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


if __name__ == "__main__":
    sys.exit(main())
