#!/usr/bin/env bash
# Fuzzes decohere-core, and the runner's parsers, with cargo-fuzz (fuzz/, its own workspace) on the stable
# toolchain. runner_parsers builds in cargo-fuzz's dev mode (unoptimised, still coverage-instrumented): an
# optimised instrumented build of the whole runner (20 monomorphised VQC sizes) takes over 20 minutes here, a
# dev build about three, and parsing is fast either way. It builds without AddressSanitizer: ASan on the
# unoptimised runner took rustc past the machine's 24 GiB (killed), against 8.3 GiB without. The runner forbids
# unsafe code, and the core's unsafe kernels are fuzzed under ASan by gate_kernels and channels.
#
# cargo-fuzz passes nightly-only flags (-Zsanitizer=address, -Cpasses=sancov-module, …); RUSTC_BOOTSTRAP=1 lets
# the stable compiler accept them. Each target first replays its saved reproducers (fuzz/regressions/<target>/),
# then fuzzes for FUZZ_SECONDS. Any crash fails the script, after printing the crashing input decoded.
#
# Environment:
#   FUZZ_SECONDS  seconds of fuzzing per target (default 30)
#   FUZZ_TARGETS  space-separated targets (default: all four)
#   FUZZ_ARGS     extra flags for `cargo fuzz build/run`, e.g. "--sanitizer none" or "--features finite-params"
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
fuzz="$root/fuzz"
seconds=${FUZZ_SECONDS:-30}
targets=${FUZZ_TARGETS:-"gate_kernels channels pauli_parse runner_parsers"}
read -r -a extra <<<"${FUZZ_ARGS:-}"

export RUSTC_BOOTSTRAP=1
# cargo-fuzz looks for its binaries under fuzz/target: keep a global CARGO_TARGET_DIR from moving them.
export CARGO_TARGET_DIR="$fuzz/target"
export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"

start=$(date +%s)
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz: installing cargo-fuzz"
    cargo install cargo-fuzz --locked
fi
echo "fuzz: $(cargo fuzz --version) ready after $(($(date +%s) - start)) s"

# Per-target build flags (the same must reach `build`, `run` and `fmt`, or cargo-fuzz rebuilds): the runner's
# target needs the `runner` feature (the core targets do not build the runner).
mode() {
    case "$1" in
        runner_parsers) echo "--dev --sanitizer none --features runner" ;;
        *) echo --release ;;
    esac
}
# Per-target RUSTFLAGS (cargo-fuzz appends its own), likewise the same for all three: runner_parsers parses
# and validates but builds no model, so the runner's quantum models are compiled for 1–4 qubits only
# (`--cfg decohere_small_models`, std-runner/src/model/qubits.rs), the bigger sizes being most of its build.
flags() {
    case "$1" in
        runner_parsers) echo "--cfg decohere_small_models" ;;
        *) echo "" ;;
    esac
}

cd "$fuzz"
t0=$(date +%s)
for t in $targets; do
    RUSTFLAGS="$(flags "$t")" cargo fuzz build $(mode "$t") "${extra[@]}" "$t"
done
echo "fuzz: built $targets in $(($(date +%s) - t0)) s"

decode() {
    echo "fuzz: $1 failed on $fuzz/$2 ($(wc -c <"$2") bytes); decoded:"
    RUSTFLAGS="$(flags "$1")" cargo fuzz fmt $(mode "$1") "${extra[@]}" "$1" "$2" 2>&1 | sed -n '/Output of/,$p' || true
}

show_crashes() {
    local t=$1 f
    for f in artifacts/"$t"/crash-* artifacts/"$t"/timeout-* artifacts/"$t"/oom-*; do
        [ -e "$f" ] && decode "$t" "$f"
    done
    return 0
}

passed=0
failed=0
failed_names=()
for t in $targets; do
    rm -rf "artifacts/$t"
    ok=1
    shopt -s nullglob
    saved=(regressions/"$t"/*)
    shopt -u nullglob
    for f in "${saved[@]}"; do
        echo "fuzz: $t: replaying saved input $f"
        if ! RUSTFLAGS="$(flags "$t")" cargo fuzz run $(mode "$t") "${extra[@]}" "$t" "$f" -- -timeout=30; then
            ok=0
            decode "$t" "$f"
        fi
    done
    if [ $ok = 1 ]; then
        echo "fuzz: $t: fuzzing for $seconds s"
        mkdir -p "corpus/$t"
        if ! RUSTFLAGS="$(flags "$t")" cargo fuzz run $(mode "$t") "${extra[@]}" "$t" -- -max_total_time="$seconds" -timeout=30 -print_final_stats=1; then
            ok=0
        fi
    fi
    if [ $ok = 1 ]; then
        passed=$((passed + 1))
    else
        failed=$((failed + 1))
        failed_names+=("$t")
        show_crashes "$t"
    fi
done

echo "fuzz: total $(($(date +%s) - start)) s"
echo "fuzz: $passed passed, $failed failed"
if [ $failed -gt 0 ]; then
    echo "fuzz: failing targets: ${failed_names[*]}"
    exit 1
fi
