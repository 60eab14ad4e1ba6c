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

Before both, the strongest peer per workload: for each workload, the fastest exact peer and the fastest sampled
peer of the like-for-like table, against decohere at that peer's precision, and the fastest row of another tool. A peer whose name ends in -f64 or
-f32 computes in that precision and fills only that column (TensorCircuit runs in both); TFQ computes in
float32; the others in float64 (their rows fill both columns, the f32 one for reference).

The ratio is peer time / decohere time (how many times faster decohere is). After the tables, one-off compile
times (`compile_*` rows: a jit-compiled peer's first call, trace + compile + one run, paid once per shape,
precision and noise level) and decohere's cost curve (one forward pass against qubit count, on each engine)
when its figures include it, with a peer's noisy forward beside it when one was timed (`cost_curve_*` rows).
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


def precision(peer):
    """The precision a peer computes in: its -f64/-f32 suffix, float32 for TFQ (qsim), else float64."""
    if peer.endswith("-f32") or peer.startswith("tfq"):
        return "f32"
    return "f64"


def tool(peer):
    """The tool a peer row belongs to: cirq, qiskit, pennylane, qulacs, tensorcircuit, tfq."""
    return peer.split("-")[0]


def explicit_precision(peer):
    return peer.endswith("-f32") or peer.endswith("-f64")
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

    compile_rows = [r for r in rows if r["workload"].startswith("compile_")]
    curve_rows = [r for r in rows if r["workload"].startswith("cost_curve_")]
    rows = [r for r in rows if r not in compile_rows and r not in curve_rows]
    head = ["workload", "peer", "peer time", "decohere f64", "ratio f64", "decohere f32", "ratio f32", "note"]
    sampled = lambda r: "traj" in r["peer"]  # noqa: E731
    peer_us = lambda r: r["value"] * TO_US.get(r.get("unit", "ms"), 1e3)  # noqa: E731

    def row(r, base, note):
        t = peer_us(r)
        cells = [r["workload"], r["peer"], fmt_time(t)]
        for prec in ("f64", "f32"):
            mine = not explicit_precision(r["peer"]) or precision(r["peer"]) == prec
            d = dec.get(f"{base}_{prec}") if base and mine else None
            cells += [fmt_time(d) if mine else "", fmt_ratio(t / d if d else None) if mine else ""]
        return cells + [note]

    like_base = lambda r: LIKE.get(r["workload"], (None, None))[sampled(r)]  # noqa: E731
    like = [row(r, like_base(r), NOTE.get((r["workload"], sampled(r)), "")) for r in sorted(rows, key=key)]
    exact = [row(r, EXACT[r["workload"]], "decohere exact, the peer a 100-trajectory estimate")
             for r in sorted(rows, key=key) if sampled(r) and r["workload"] in EXACT]

    # The strongest peer per workload and kind (exact / sampled), against decohere at its precision.
    strong_head = ["workload", "kind", "strongest peer", "peer time", "decohere", "ratio", "strongest other tool (ratio)", "note"]
    strong = []
    for wl in ORDER + sorted({r["workload"] for r in rows} - set(ORDER)):
        for kind, is_sampled in (("exact", False), ("sampled", True)):
            cand = sorted((r for r in rows if r["workload"] == wl and sampled(r) == is_sampled), key=peer_us)
            if not cand:
                continue
            r = cand[0]
            prec = precision(r["peer"])
            d = dec.get(f"{like_base(r)}_{prec}") if like_base(r) else None
            # The runner-up from another tool (not the same tool in its other precision), with its own ratio.
            other = next((c for c in cand if tool(c["peer"]) != tool(r["peer"])), None)
            nxt = ""
            if other:
                d2 = dec.get(f"{like_base(other)}_{precision(other['peer'])}") if like_base(other) else None
                nxt = f"{other['peer']} {fmt_time(peer_us(other))} ({fmt_ratio(peer_us(other) / d2 if d2 else None)})"
            strong.append([wl, kind, r["peer"], fmt_time(peer_us(r)), f"{fmt_time(d)} ({prec})" if d else "—",
                           fmt_ratio(peer_us(r) / d if d else None), nxt, NOTE.get((wl, is_sampled), "")])
    compile_head = ["compiled once for", "peer", "first call", "then, per call"]
    timed = {(r["peer"], r["workload"]): peer_us(r) for r in rows + curve_rows}
    compiles = [[r["workload"][len("compile_"):], r["peer"], fmt_time(peer_us(r)),
                 fmt_time(timed.get((r["peer"], r["workload"][len("compile_"):])))]
                for r in sorted(compile_rows, key=lambda r: (r["peer"], key({**r, "workload": r["workload"][8:]})))]
    tables = (
        ("The strongest peer per workload", strong_head, strong, (0, 1, 2, 6, 7)),
        ("Like for like", head, like, (0, 1, 7)),
        ("A sampled peer against decohere's exact density matrix", head, exact, (0, 1, 7)),
        ("One-off compile time of the jit-compiled peers", compile_head, compiles, (0, 1)),
    )
    for title, th, table, left in tables:
        if not table:
            continue
        print(("### " if args.markdown else "") + title)
        print()
        print_table(th, table, left, args.markdown)
        print()
    print_curve(dec, curve_rows, args.markdown)
    if not dec:
        print("(no decohere figures: ratios left empty)", file=sys.stderr)
    return 0


def print_table(head, table, left, markdown):
    """Columns whose index is in `left` are text (left-aligned); the rest are figures."""
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "|".join("---" if i in left else "---:" for i in range(len(head))) + "|")
        for c in table:
            print("| " + " | ".join(c) + " |")
        return
    widths = [max(len(h), *(len(c[i]) for c in table)) for i, h in enumerate(head)]
    for c in [head, ["-" * w for w in widths]] + table:
        print("  ".join(x.ljust(w) if i in left else x.rjust(w) for i, (x, w) in enumerate(zip(c, widths))).rstrip())


CURVE = [
    ("density", "reference density matrix"),
    ("pauli", "compiled, Pauli basis (trains noisy)"),
    ("statevector", "compiled statevector (trains noiseless)"),
]


def print_curve(dec, peer_rows, markdown):
    """decohere's cost curve (one forward pass, 5 layers, f64, against qubit count), when its figures have it,
    and each peer's noisy forward on the same circuits with its ratio to decohere's compiled Pauli engine
    (both exact under the same noise)."""
    qubits = [q for q in range(1, 11) if f"cost_curve_forward_density_{q}q_f64" in dec]
    if not qubits:
        return
    head = ["one forward, f64"] + [f"{q} q" for q in qubits]
    table = [[label] + [fmt_time(dec.get(f"cost_curve_forward_{eng}_{q}q_f64")) for q in qubits] for eng, label in CURVE]
    for peer in sorted({r["peer"] for r in peer_rows}):
        t = {r["workload"]: r["value"] * TO_US.get(r.get("unit", "ms"), 1e3) for r in peer_rows if r["peer"] == peer}
        times = [t.get(f"cost_curve_forward_density_{q}q") for q in qubits]
        pauli = [dec.get(f"cost_curve_forward_pauli_{q}q_f64") for q in qubits]
        table.append([f"{peer} (noisy)"] + [fmt_time(x) for x in times])
        table.append([f"ratio {peer} / compiled Pauli"] + [fmt_ratio(x / y if x and y else None) for x, y in zip(times, pauli)])
    print()
    print_table(head, table, (0,), markdown)


if __name__ == "__main__":
    sys.exit(main())
