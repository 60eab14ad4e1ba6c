#!/usr/bin/env python3
"""Bad input at every entry point of the `decohere` CLI, one class at a time.

    python3 tests/bad-input/probe.py [--bin target/release/decohere] [--markdown]

Each case runs the binary on one kind of bad input — on the command line, in a TOML config, in a checkpoint
JSON, in a training state file (`train --resume`), in a sweep's results, or in where output goes (an unwritable path, a full disk: a 256 KiB tmpfs when
run as root, skipped otherwise) — and expects: exit status 2, exactly one line on stderr naming the bad value,
no traceback or panic, and no partial file left behind (the output directory absent or as before). Prints
a table (Markdown with --markdown) and exits 1 if any case does not behave. Standard library only.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zlib


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("--bin", default=os.path.join(root, "target", "release", "decohere"))
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    binary = os.path.abspath(args.bin)
    if not os.access(binary, os.X_OK):
        sys.exit(f"probe: {binary} is not an executable (cargo build --release, or --bin)")
    work = tempfile.mkdtemp(prefix="decohere-bad-input-")
    rows, failures = [], []

    def run(argv, timeout=120):
        return subprocess.run([binary] + argv, capture_output=True, text=True, timeout=timeout)

    def snapshot(path):
        if not os.path.exists(path):
            return None
        out = {}
        for d, _, files in os.walk(path):
            for f in files:
                p = os.path.join(d, f)
                with open(p, "rb") as fh:
                    out[os.path.relpath(p, path)] = fh.read()
        return out

    def case(entry, what, argv, needle, out=None):
        """A refusal: exit 2; the last stderr line is the one `error:` line, naming `needle` (any case);
        lines before it may only be the run's plan (printed before the work starts); no panic; `out` as
        before (absent, or the same files), or — where the error comes after work began — only whole
        files, no temporaries."""
        before = snapshot(out) if out else None
        r = run(argv)
        err = r.stderr.rstrip("\n")
        lines = err.split("\n") if err else []
        errors = [l for l in lines if l.startswith("error")]
        problems = []
        if r.returncode != 2:
            problems.append(f"exit {r.returncode}")
        if len(errors) != 1 or lines[-1:] != errors:
            problems.append(f"{len(errors)} error lines of {len(lines)}")
        if "panicked" in err or "RUST_BACKTRACE" in err:
            problems.append("a panic")
        if needle.lower() not in err.lower():
            problems.append(f"does not name {needle!r}")
        after = snapshot(out) if out else None
        if out and after != before:
            temporaries = [f for f in (after or {}) if ".tmp-" in f]
            if temporaries or before is not None:
                problems.append("files changed in " + os.path.basename(out) + f": {sorted(after or {})}")
        if not out or after == before:
            kept = ", nothing written"
        elif not after:
            kept = ", nothing written (an empty directory)"
        else:
            kept = f", whole files only ({', '.join(sorted(after))})"
        behaviour = "exit 2, one line" + kept
        if problems:
            behaviour = "; ".join(problems)
        rows.append((entry, what, errors[-1] if errors else (lines[-1] if lines else "(nothing)"), behaviour))
        if problems:
            failures.append(f"{entry} / {what}: {behaviour}\n    decohere {' '.join(argv)}\n    stderr: {err!r}")

    out = os.path.join(work, "never")
    o = ["--out", out]
    smoke = ["train", "--preset", "smoke", "--quiet"]
    # --- the command line
    case("CLI", "unknown preset", ["train", "--preset", "nope"] + o, "nope", out)
    case("CLI", "malformed number", smoke + ["--noise", "0.1.2"] + o, "0.1.2", out)
    case("CLI", "NaN", smoke + ["--noise", "nan"] + o, "nan", out)
    case("CLI", "infinity", smoke + ["--noise", "inf"] + o, "inf", out)
    case("CLI", "out of range", smoke + ["--noise", "0.8"] + o, "0.8", out)
    case("CLI", "negative", smoke + ["--lr", "-0.01"] + o, "-0.01", out)
    case("CLI", "zero size", smoke + ["--layers", "0"] + o, "layers = 0", out)
    case("CLI", "too large for the simulator", ["train", "--env", "GridWorld-16x16:onehot", "--model", "vqc"] + o,
         "256 qubits", out)
    case("CLI", "needs a density matrix past 10 qubits",
         ["train", "--env", "FrozenLake-v1:onehot", "--model", "vqc", "--noise", "0.003"] + o,
         "16-qubit model has no density matrix", out)
    case("CLI", "unknown environment", ["train", "--env", "CartPole-v9"] + o, "CartPole-v9", out)
    case("CLI", "algorithm that cannot act on the space", ["train", "--preset", "pendulum-ppo", "--algo", "dqn"] + o,
         "Pendulum-v1", out)
    case("CLI", "value with a line break", smoke + ["--estimator", "shots:\n1"] + o, "shots:\\n1", out)
    case("CLI", "bad shard", ["sweep", "--preset", "tiny", "--shard", "3/2"] + o, "3/2", out)
    # --- TOML configs
    def toml(name, text):
        p = os.path.join(work, name)
        with open(p, "w") as f:
            f.write(text)
        return p

    base = 'env = "FrozenLake-v1"\nepisodes = 2\n[model]\nkind = "vqc"\n'
    case("TOML", "malformed", ["train", "--config", toml("a.toml", 'env = "CartPole-v1"\nepisodes = [\n')] + o,
         "a.toml", out)
    case("TOML", "truncated", ["train", "--config", toml("b.toml", base[:30])] + o, "b.toml", out)
    case("TOML", "unknown field", ["train", "--config", toml("c.toml", "episodez = 3\n" + base)] + o, "episodez", out)
    case("TOML", "wrong type", ["train", "--config", toml("d.toml", base.replace("episodes = 2", 'episodes = "many"'))]
         + o, "many", out)
    case("TOML", "NaN", ["train", "--config", toml("e.toml", base + "[noise]\np = nan\n")] + o, "NaN", out)
    case("TOML", "out of range", ["train", "--config", toml("f.toml", base + "[noise]\np = 2.0\n")] + o, "p = 2", out)
    with open(os.path.join(root, "std-runner", "sweeps", "seed002-noiseless.toml")) as f:
        sweep_text = f.read()
    case("TOML", "sweep: unknown task", ["sweep", "--config", toml("g.toml", sweep_text.replace(
        "seed002-reinforce", "seed002-nope", 1))] + o, "seed002-nope", out)
    # --- checkpoints
    ck_dir = os.path.join(work, "ck")
    r = run(smoke + ["--episodes", "1", "--eval-episodes", "1", "--out", ck_dir])
    assert r.returncode == 0, r.stderr
    with open(os.path.join(ck_dir, "checkpoint.json")) as f:
        good = json.load(f)
    text = json.dumps(good)

    def checkpoint(name, content):
        p = os.path.join(work, name)
        with open(p, "w") as f:
            f.write(content if isinstance(content, str) else json.dumps(content))
        return p

    def edited(**changes):
        c = json.loads(text)
        for path, value in changes.items():
            node = c
            keys = path.split("__")
            for k in keys[:-1]:
                node = node[k]
            node[keys[-1]] = value
        return c

    ev = lambda p: ["eval", "--checkpoint", p, "--episodes", "1"]  # noqa: E731
    case("checkpoint", "missing file", ev(os.path.join(work, "missing.json")), "missing.json")
    case("checkpoint", "truncated", ev(checkpoint("t.json", text[: len(text) // 2])), "t.json")
    case("checkpoint", "not JSON", ev(checkpoint("n.json", "\x00\x01binary")), "n.json")
    case("checkpoint", "wrong format version", ev(checkpoint("v.json", edited(format="decohere-checkpoint/9"))),
         "decohere-checkpoint/9")
    case("checkpoint", "wrong sizes", ev(checkpoint("s.json", edited(params__w=[1.0]))), "params.w")
    case("checkpoint", "infinite parameter (1e999)", ev(checkpoint("i.json", text.replace('"w": [', '"w": [1e999, ', 1))),
         "i.json")
    case("checkpoint", "NaN parameter", ev(checkpoint("nan.json", text.replace('"w": [', '"w": [NaN, ', 1))), "nan.json")
    case("checkpoint", "unknown model kind", ev(checkpoint("k.json", edited(model__kind="transformer"))), "transformer")
    case("checkpoint", "observation of the wrong size",
         ["q-values", "--checkpoint", os.path.join(ck_dir, "checkpoint.json"), "--obs", "1,2"], "--obs has 2 values")
    case("checkpoint", "NaN observation",
         ["q-values", "--checkpoint", os.path.join(ck_dir, "checkpoint.json"), "--obs", "nan,0,0,0"], "nan")
    # --- training state files (train --resume)
    st_dir = os.path.join(work, "st")
    r = run(smoke + ["--episodes", "2", "--eval-episodes", "1", "--checkpoint-every", "1", "--out", st_dir])
    assert r.returncode == 0, r.stderr
    state = os.path.join(st_dir, "state.bin")
    with open(state, "rb") as f:
        good_state = f.read()

    def resume_with(content):
        with open(state, "wb") as f:
            f.write(content)
        return ["train", "--resume", st_dir]

    def reheadered(edit):
        """The state with its header JSON edited and the checksum recomputed: whole, but not this agent's."""
        n = int.from_bytes(good_state[16:24], "little")
        header = json.loads(good_state[24:24 + n])
        edit(header)
        h = json.dumps(header).encode()
        body = good_state[:16] + len(h).to_bytes(8, "little") + h + good_state[24 + n:-4]
        return body + zlib.crc32(body).to_bytes(4, "little")

    flipped = bytearray(good_state)
    flipped[len(flipped) // 2] ^= 0x10
    case("state file", "truncated", resume_with(good_state[: len(good_state) // 2]), "truncated or corrupted", st_dir)
    case("state file", "one bit flipped", resume_with(bytes(flipped)), "truncated or corrupted", st_dir)
    case("state file", "empty", resume_with(b""), "not a decohere training state", st_dir)
    case("state file", "not a state file (a checkpoint)", resume_with(text.encode()), "not a decohere training state",
         st_dir)
    case("state file", "wrong format version", resume_with(b"decohere-state/9" + good_state[16:]),
         "decohere-state/9", st_dir)
    case("state file", "whole, but of another model (layers 2 -> 3)",
         resume_with(reheadered(lambda h: h["config"]["model"].update(layers=3))), "does not fit", st_dir)
    resume_with(good_state)
    case("state file", "a configuration flag with --resume", ["train", "--resume", st_dir, "--episodes", "5"],
         "--resume takes", st_dir)
    case("state file", "missing", ["train", "--resume", os.path.join(work, "no-run")], "state.bin")
    case("CLI", "negative state interval", ["sweep", "--preset", "tiny", "--cell-state-every", "-1"] + o, "-1", out)
    # --- sweep results (resuming)
    sw = os.path.join(work, "sweep")
    r = run(["sweep", "--preset", "tiny", "--quiet", "--shard", "1/3", "--out", sw])
    assert r.returncode == 0, r.stderr
    runs = os.path.join(sw, "runs.jsonl")
    with open(runs) as f:
        lines = f.read()
    with open(runs, "w") as f:
        f.write(lines + lines.splitlines()[0][:40])  # a torn last line, as a kill mid-write would leave
    # Not a refusal: a kill leaves at most a torn last line, which the resumed sweep cuts off and re-runs.
    r = run(["sweep", "--preset", "tiny", "--quiet", "--out", sw])
    clean = os.path.join(work, "clean")
    run(["sweep", "--preset", "tiny", "--quiet", "--out", clean])
    same = subprocess.run([sys.executable, os.path.join(root, "tests", "repro", "compare_runs.py"),
                           os.path.join(clean, "runs.jsonl"), runs], capture_output=True, text=True)
    ok = r.returncode == 0 and same.returncode == 0
    rows.append(("results", "torn last line of runs.jsonl (a kill mid-write)", same.stdout.strip().splitlines()[-1],
                 "cut off and the cell re-run; equal to a clean run" if ok else "NOT recovered"))
    if not ok:
        failures.append(f"results / torn line: {r.stderr!r} {same.stdout!r}")
    # Not a refusal either: a damaged cell state (cells/) is ignored and that cell starts over.
    fresh = os.path.join(work, "fresh")
    os.makedirs(os.path.join(fresh, "cells"))
    with open(os.path.join(fresh, "cells", "cell-00000.state.bin"), "wb") as f:
        f.write(good_state[: len(good_state) // 3])
    r = run(["sweep", "--preset", "tiny", "--quiet", "--out", fresh])
    same = subprocess.run([sys.executable, os.path.join(root, "tests", "repro", "compare_runs.py"),
                           os.path.join(clean, "runs.jsonl"), os.path.join(fresh, "runs.jsonl")],
                          capture_output=True, text=True)
    ok = r.returncode == 0 and same.returncode == 0 and "starts over" in r.stderr
    note = [l for l in r.stderr.splitlines() if "starts over" in l]
    rows.append(("results", "damaged cell state in cells/ (a kill mid-write)", note[0] if note else r.stderr.strip(),
                 "ignored and the cell started over; equal to a clean run" if ok else "NOT recovered"))
    if not ok:
        failures.append(f"results / damaged cell state: {r.stderr!r} {same.stdout!r}")
    with open(runs, "a") as f:
        f.write("{not json}\n")
    case("results", "corrupt whole line in runs.jsonl", ["sweep", "--preset", "tiny", "--quiet", "--out", sw],
         "runs.jsonl", sw)
    # --- where output goes
    case("output", "unwritable directory", smoke + ["--episodes", "1", "--out", "/proc/decohere"], "/proc/decohere")
    blocker = os.path.join(work, "a-file")
    with open(blocker, "w") as f:
        f.write("x")
    case("output", "a file where the directory goes", smoke + ["--episodes", "1", "--out", blocker], "a-file")
    full = os.path.join(work, "full")
    os.makedirs(full)
    mounted = False
    if os.geteuid() == 0:
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", full]).returncode == 0
    if mounted:
        try:
            with open(os.path.join(full, "filler"), "wb") as f:
                try:
                    f.write(b"\0" * (1 << 20))
                except OSError:
                    pass  # the disk is now full but for a few blocks
            case("output", "disk full (tmpfs)", smoke + ["--episodes", "3", "--out", os.path.join(full, "run")],
                 "No space left", os.path.join(full, "run"))
        finally:
            subprocess.run(["umount", full])
    else:
        rows.append(("output", "disk full (tmpfs)", "(not run: needs root to mount a tmpfs)", "skipped"))

    shutil.rmtree(work, ignore_errors=True)
    if args.markdown:
        print("| entry point | bad input | what decohere says (stderr) | behaviour |")
        print("|---|---|---|---|")
        for e, w, msg, b in rows:
            msg = msg.replace("|", "\\|").replace(work, "…")
            print(f"| {e} | {w} | `{msg}` | {b} |")
    else:
        for e, w, msg, b in rows:
            print(f"{e:11} {w:40} {b}\n            {msg.replace(work, '…')}")
    print(f"{len(rows)} cases, {len(failures)} misbehaved", file=sys.stderr)
    for f in failures:
        print("MISBEHAVED " + f, file=sys.stderr)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
