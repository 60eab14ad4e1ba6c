#!/usr/bin/env bash
# Times decohere and its peers on the same workload and prints the ratio table.
#
#   tests/peers/compare.sh [--quick] [--markdown] [--threads N] [--decohere-json FILE | --no-decohere] [-- ARGS]
#
#   --quick              fewer repetitions everywhere (noisier figures)
#   --markdown           print the table as Markdown
#   --decohere-json FILE use figures from an earlier `decohere bench --json` instead of running it
#   --no-decohere        peers only (ratios left empty)
#   --threads N          limit every peer to N threads (default: each peer's own default)
#   -- ARGS              passed on to bench_peers.py (e.g. -- --pennylane-batch broadcast)
#
# Venvs: $PEERS_VENV (default tests/peers/.venv, requirements.txt: Cirq, Qiskit Aer, PennyLane, Qulacs),
# $PEERS_VENV_TC (default tests/peers/.venv-tc, requirements-tensorcircuit.txt: TensorCircuit + JAX) and
# $PEERS_VENV_TFQ (default tests/peers/.venv-tfq, requirements-tfq.txt); a missing one is skipped with the
# commands that create it. Output files go to $PEERS_OUT (default tests/peers/results/).
# Time, 2 cores, --threads 1: about 28 min with the release build (TensorCircuit's jit compiles take ~11 of
# them); --quick 12.5 min with the binary built (no gradient checks, no TensorCircuit cost curve; the other
# compiles stay).
# Every step runs after the previous one ends; run nothing else meanwhile (timings are wall clock).
set -uo pipefail
all_args="$*"

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${PEERS_VENV:-$here/.venv}"
venv_tfq="${PEERS_VENV_TFQ:-$here/.venv-tfq}"
venv_tc="${PEERS_VENV_TC:-$here/.venv-tc}"
out="${PEERS_OUT:-$here/results}"

quick=()
threads=()
markdown=()
decohere_json=""
run_decohere=1
peer_args=(--pennylane-batch both)
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) quick=(--quick) ;;
        --markdown) markdown=(--markdown) ;;
        --decohere-json) decohere_json="$2"; shift ;;
        --no-decohere) run_decohere=0 ;;
        --threads) threads=(--threads "$2"); shift ;;
        --) shift; peer_args=("$@"); break ;;
        -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
        *) echo "compare.sh: unknown argument $1 (try --help)" >&2; exit 2 ;;
    esac
    shift
done

how_to() {  # how_to VENV REQUIREMENTS
    echo "    python3.11 -m venv $1" >&2
    echo "    $1/bin/pip install -r $2" >&2
}

have_main=0; have_tfq=0; have_tc=0
[ -x "$venv/bin/python" ] && have_main=1
[ -x "$venv_tfq/bin/python" ] && have_tfq=1
[ -x "$venv_tc/bin/python" ] && have_tc=1
if [ $have_main = 0 ]; then
    echo "note: no venv at $venv (Cirq, PennyLane, Qiskit Aer, Qulacs); create it with:" >&2
    how_to "$venv" "$here/requirements.txt"
fi
if [ $have_tc = 0 ]; then
    echo "note: no venv at $venv_tc (TensorCircuit with JAX); create it with:" >&2
    how_to "$venv_tc" "$here/requirements-tensorcircuit.txt"
fi
if [ $have_tfq = 0 ]; then
    echo "note: no venv at $venv_tfq (TensorFlow Quantum); create it with:" >&2
    how_to "$venv_tfq" "$here/requirements-tfq.txt"
fi
if [ $have_main = 0 ] && [ $have_tfq = 0 ] && [ $have_tc = 0 ]; then
    echo "compare.sh: no peer venv: create at least one (see above, or tests/peers/README.md)" >&2
    exit 1
fi

mkdir -p "$out"
status=0

# where and on what the figures were taken, for the record beside them
{
    echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "commit: $(cd "$root" && git rev-parse HEAD 2>/dev/null)$(cd "$root" && git diff --quiet 2>/dev/null || echo ' (with uncommitted changes)')"
    echo "cpu: $(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores"
    echo "kernel: $(uname -sr)"
    echo "rustc: $(rustc --version 2>/dev/null)"
    echo "load average at start: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null)"
    echo "arguments: $all_args"
} > "$out/machine.txt"

# decohere's own figures
if [ -n "$decohere_json" ]; then
    [ -r "$decohere_json" ] || { echo "compare.sh: cannot read $decohere_json" >&2; exit 1; }
    [ "$(realpath "$decohere_json")" = "$(realpath -m "$out/decohere.jsonl")" ] || cp "$decohere_json" "$out/decohere.jsonl"
elif [ $run_decohere = 1 ]; then
    echo "=== decohere bench (cargo run --release -p decohere -- bench --json ${quick[*]})" >&2
    (cd "$root" && cargo build --release -p decohere >&2 && \
        cargo run --release -q -p decohere -- bench --json "${quick[@]}") > "$out/decohere.jsonl" \
        || { echo "compare.sh: decohere bench failed" >&2; status=1; }
else
    rm -f "$out/decohere.jsonl"
fi

# peers, one venv after the other; decohere's own expectations are checked against Cirq first, like
# every peer's (the binary just built, or the one whose --decohere-json figures are used)
main_peers=cirq,qiskit,pennylane,qulacs
decohere_check=()
if [ $run_decohere = 1 ] && [ -x "$root/target/release/decohere" ]; then
    main_peers=decohere,$main_peers
    decohere_check=(--decohere "$root/target/release/decohere")
fi
if [ $have_main = 1 ]; then
    echo "=== peers: decohere's expectations, Cirq, Qiskit Aer, PennyLane, Qulacs ($venv)" >&2
    "$venv/bin/python" "$here/bench_peers.py" --peers "$main_peers" "${decohere_check[@]}" "${quick[@]}" "${threads[@]}" "${peer_args[@]}" \
        2>&1 > "$out/peers.jsonl" | tee "$out/peers.log" >&2 || status=1
else
    rm -f "$out/peers.jsonl"
fi
if [ $have_tc = 1 ]; then
    echo "=== peers: TensorCircuit with JAX ($venv_tc)" >&2
    "$venv_tc/bin/python" "$here/bench_peers.py" --peers tensorcircuit "${quick[@]}" "${threads[@]}" "${peer_args[@]}" \
        2>&1 > "$out/peers-tc.jsonl" | tee "$out/peers-tc.log" >&2 || status=1
else
    rm -f "$out/peers-tc.jsonl"
fi
if [ $have_tfq = 1 ]; then
    echo "=== peers: TensorFlow Quantum ($venv_tfq)" >&2
    TF_USE_LEGACY_KERAS=1 TF_CPP_MIN_LOG_LEVEL="${TF_CPP_MIN_LOG_LEVEL:-2}" \
        "$venv_tfq/bin/python" "$here/bench_peers.py" --peers tfq "${quick[@]}" "${threads[@]}" "${peer_args[@]}" \
        2>&1 > "$out/peers-tfq.jsonl" | tee "$out/peers-tfq.log" >&2 || status=1
else
    rm -f "$out/peers-tfq.jsonl"
fi

echo "=== ratio table (peer time / decohere time); raw figures in $out" >&2
python_for_ratio="$venv/bin/python"
[ $have_main = 1 ] || python_for_ratio="$venv_tc/bin/python"
[ $have_main = 1 ] || [ $have_tc = 1 ] || python_for_ratio="$venv_tfq/bin/python"
dec_arg=()
[ -s "$out/decohere.jsonl" ] && dec_arg=(--decohere "$out/decohere.jsonl")
files=()
for f in "$out/peers.jsonl" "$out/peers-tc.jsonl" "$out/peers-tfq.jsonl"; do [ -s "$f" ] && files+=("$f"); done
if [ ${#files[@]} -eq 0 ]; then
    echo "compare.sh: no peer figures were produced" >&2
    exit 1
fi
"$python_for_ratio" "$here/ratio.py" "${dec_arg[@]}" "${markdown[@]}" "${files[@]}" | tee "$out/ratios.txt"
echo "load average at end: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null)" >> "$out/machine.txt"
[ $status = 0 ] || echo "compare.sh: some step failed or a check did not pass (see the logs above)" >&2
exit $status
