#!/usr/bin/env python3
"""Ratio table: each peer's time over decohere's time on the same workload.

    python ratio.py --decohere decohere.jsonl peers.jsonl [peers-tfq.jsonl ...] [--markdown]

Peer lines come from bench_peers.py ({"peer", "workload", "unit": "ms", "value", "reps"});
decohere's from `decohere bench --json` ({"metric", "unit": "us", "value", "reps"}).
Lines that are not JSON objects are ignored, so captured logs can be fed as they are.

Two tables. The first, like for like: each peer row against the decohere figure that computes the same
thing the same way — the exact density matrix against the exact density-matrix peers (Cirq, PennyLane
default.mixed, Qiskit Aer), TensorFlow Quantum's 100-trajectory estimate against decohere's `trajectories:100`
(its gradient, parameter shift over trajectories, against the same; its DQN update against decohere's
trajectory update, whose gradient is the adjoint of the same trajectories: labelled), statevector against
statevector; single-sample forwards and gradients with fresh parameters on every call (compile included), as
a peer resolves its parameters per call. The second: TFQ's sampled rows against decohere's exact density
matrix — what a researcher gets instead (an exact value rather than a 100-trajectory estimate), labelled so.
Suffix _f64 / _f32 for the precision; TFQ computes in float32.

The ratio is peer time / decohere time (how many times faster decohere is). After the tables, decohere's cost
curve (one forward pass against qubit count, on each engine) when its figures include it.
"""

import argparse
import json
import sys

# workload -> (decohere metric for an exact peer, for a trajectory peer), without the precision suffix
LIKE = {
    "forward_p0.003": ("forward_fresh_params_density_p0.003", "forward_fresh_params_traj100_p0.003"),
    "forward_batch16_p0.003": ("forward_batch16_density_p0.003", "forward_batch16_traj100_p0.003"),
    "forward_gradient_p0.003": ("forward_gradient_fresh_params_density_p0.003",
                                "forward_gradient_traj100_paramshift_p0.003"),
    "dqn_update_batch16_p0.003": ("dqn_update_batch16_density_p0.003", "dqn_update_batch16_traj100_p0.003"),
    "forward_noiseless": ("forward_fresh_params_statevector_noiseless",) * 2,
    "forward_batch16_noiseless": ("forward_batch16_statevector_noiseless",) * 2,
    "forward_gradient_noiseless": ("forward_gradient_fresh_params_statevector_noiseless",) * 2,
    "dqn_update_batch16_noiseless": ("dqn_update_batch16_statevector_noiseless",) * 2,
}
# What a like-for-like row compares, in words (empty: the same computation).
NOTE = {
    ("dqn_update_batch16_p0.003", True): "decohere: adjoint gradient of the same 100 trajectories",
}
# The second table: a sampled peer's noisy rows against decohere's exact density matrix.
EXACT = {
    "forward_p0.003": "forward_fresh_params_density_p0.003",
    "forward_batch16_p0.003": "forward_batch16_density_p0.003",
    "forward_gradient_p0.003": "forward_gradient_fresh_params_density_p0.003",
    "dqn_update_batch16_p0.003": "dqn_update_batch16_density_p0.003",
}
ORDER = list(LIKE)
TO_US = {"ns": 1e-3, "us": 1.0, "µs": 1.0, "ms": 1e3, "s": 1e6}


def read_jsonl(path):
    out = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line.startswith("{"):
                continue
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return out


def fmt_time(us):
    if us is None:
        return "—"
    if us >= 1e6:
        return f"{us / 1e6:.2f} s"
    if us >= 1e3:
        return f"{us / 1e3:.2f} ms"
    return f"{us:.2f} µs"


def fmt_ratio(r):
    if r is None:
        return "—"
    if r >= 100:
        return f"{r:,.0f}×"
    return f"{r:.1f}×"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("peers", nargs="+", help="JSON-lines files from bench_peers.py")
    ap.add_argument("--decohere", help="JSON-lines file from `decohere bench --json`")
    ap.add_argument("--markdown", action="store_true", help="a Markdown table (default: aligned text)")
    args = ap.parse_args()

    rows = []
    for p in args.peers:
        try:
            rows += [r for r in read_jsonl(p) if "peer" in r and "workload" in r]
        except FileNotFoundError:
            print(f"note: {p} not found, skipped", file=sys.stderr)
    dec = {}
    if args.decohere:
        try:
            for m in read_jsonl(args.decohere):
                if "metric" in m and m.get("unit") in TO_US:
                    dec[m["metric"]] = m["value"] * TO_US[m["unit"]]
        except FileNotFoundError:
            print(f"note: {args.decohere} not found; no ratios", file=sys.stderr)
    if not rows:
        print("no peer figures", file=sys.stderr)
        return 1

    def key(r):
        w = r["workload"]
        return (ORDER.index(w) if w in ORDER else len(ORDER), w, r["peer"])

    head = ["workload", "peer", "peer time", "decohere f64", "ratio f64", "decohere f32", "ratio f32", "note"]

    def row(r, base, note):
        t = r["value"] * TO_US.get(r.get("unit", "ms"), 1e3)
        cells = [r["workload"], r["peer"], fmt_time(t)]
        for prec in ("f64", "f32"):
            d = dec.get(f"{base}_{prec}") if base else None
            cells += [fmt_time(d), fmt_ratio(t / d if d else None)]
        return cells + [note]

    sampled = lambda r: "traj" in r["peer"]  # noqa: E731
    like = [row(r, LIKE.get(r["workload"], (None, None))[sampled(r)], NOTE.get((r["workload"], sampled(r)), ""))
            for r in sorted(rows, key=key)]
    exact = [row(r, EXACT[r["workload"]], "decohere exact, the peer a 100-trajectory estimate")
             for r in sorted(rows, key=key) if sampled(r) and r["workload"] in EXACT]
    for title, table in (("Like for like", like), ("A sampled peer against decohere's exact density matrix", exact)):
        if not table:
            continue
        print(("### " if args.markdown else "") + title)
        print()
        if args.markdown:
            print("| " + " | ".join(head) + " |")
            print("|" + "|".join("---" if i < 2 or i == 7 else "---:" for i in range(len(head))) + "|")
            for c in table:
                print("| " + " | ".join(c) + " |")
        else:
            widths = [max(len(h), *(len(c[i]) for c in table)) for i, h in enumerate(head)]
            line = lambda cs: "  ".join(c.ljust(w) if i < 2 or i == 7 else c.rjust(w) for i, (c, w) in enumerate(zip(cs, widths)))  # noqa: E731
            print(line(head))
            print(line(["-" * w for w in widths]))
            for c in table:
                print(line(c))
        print()
    print_curve(dec, args.markdown)
    if not dec:
        print("(no decohere figures: ratios left empty)", file=sys.stderr)
    return 0


CURVE = [
    ("density", "reference density matrix"),
    ("pauli", "compiled, Pauli basis (trains noisy)"),
    ("statevector", "compiled statevector (trains noiseless)"),
]


def print_curve(dec, markdown):
    """decohere's cost curve (one forward pass, 5 layers, f64, against qubit count), when its figures have it."""
    qubits = [q for q in range(1, 11) if f"cost_curve_forward_density_{q}q_f64" in dec]
    if not qubits:
        return
    head = ["one forward, f64"] + [f"{q} q" for q in qubits]
    table = [[label] + [fmt_time(dec.get(f"cost_curve_forward_{eng}_{q}q_f64")) for q in qubits] for eng, label in CURVE]
    print()
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|---|" + "---:|" * len(qubits))
        for c in table:
            print("| " + " | ".join(c) + " |")
    else:
        widths = [max(len(h), *(len(c[i]) for c in table)) for i, h in enumerate(head)]
        for c in [head] + table:
            print("  ".join(x.ljust(w) if i == 0 else x.rjust(w) for i, (x, w) in enumerate(zip(c, widths))))


if __name__ == "__main__":
    sys.exit(main())
