#!/usr/bin/env bash
# Builds the Cortex-M4F firmwares, runs them on QEMU, prints their footprints and checks what they printed
# against the same computation on the host (tests/tests/embedded_host.rs).
#
# Three builds of the three firmwares (decohere-embedded-cortex-m: DQN; reinforce; icount):
#   semihosting  target/          formatted prints over semihosting, QEMU mps2-an386 (Cortex-M4F)
#   defmt        target-defmt/    defmt frames over semihosting, decoded by defmt-print, QEMU mps2-an386
#   stm32f4      target-stm32f4/  defmt over RTT, the STM32F407 memory map; for `probe-rs run` on a board.
#                                 QEMU's netduinoplus2 (an STM32F405, the same memory map) runs each firmware
#                                 to its exit status; its RTT log needs a probe, so nothing is compared.
# Every semihosting and defmt firmware runs under QEMU with `-icount shift=0`, where SysTick counts instructions
# exactly (src/clock.rs): the learning firmwares print what their training took, the icount one its kernels.
#
# Installs what is missing: the thumbv7em-none-eabihf target (rustup), qemu-system-arm (Debian's package, as
# root) and defmt-print (cargo install). Fails if a build fails, a firmware does not exit 0 within the timeout,
# or the host disagrees; with EMBEDDED_FOOTPRINT_STRICT=1 also if any firmware is over budget.
#
# Environment:
#   EMBEDDED_TIMEOUT            seconds each QEMU run may take (default 1800; the longest takes ~3 min idle)
#   EMBEDDED_FOOTPRINT_STRICT   1: fail when flash > 64 KiB or RAM incl. stack > 32 KiB (default: report)
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
target=thumbv7em-none-eabihf
export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"
timeout_s=${EMBEDDED_TIMEOUT:-1800}
defmt_print_version=1.2.0

if ! rustup target list --installed | grep -qx "$target"; then
    echo "embedded: installing the $target target"
    rustup target add "$target"
fi
if ! command -v qemu-system-arm >/dev/null 2>&1; then
    echo "embedded: installing qemu-system-arm"
    if [ "$(id -u)" -ne 0 ]; then
        echo "embedded: qemu-system-arm is missing and this is not root: apt-get install qemu-system-arm" >&2
        exit 1
    fi
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends qemu-system-arm
fi
echo "embedded: $(qemu-system-arm --version | head -n 1)"
# Not `defmt-print --version | grep -q`: grep stops reading at the first match and, under pipefail, the
# writer's broken pipe would fail the test.
if ! grep -q "$defmt_print_version" <<<"$(defmt-print --version 2>/dev/null || true)"; then
    echo "embedded: installing defmt-print $defmt_print_version"
    t0=$(date +%s)
    cargo install --quiet --locked defmt-print --version "$defmt_print_version"
    echo "embedded: installed defmt-print in $(($(date +%s) - t0)) s"
fi

# The firmware crate is its own workspace, outside the main one's `cargo fmt --all` and clippy: checked here,
# for each build.
(cd "$here" && cargo fmt -- --check)
(cd "$here" && CARGO_TARGET_DIR="$here/target" cargo clippy --release -- -D warnings)
(cd "$here" && CARGO_TARGET_DIR="$here/target-defmt" cargo clippy --release --features defmt -- -D warnings)
(cd "$here" && CARGO_TARGET_DIR="$here/target-stm32f4" cargo clippy --release --features stm32f4 -- -D warnings)

# The demo has its own workspace; each build its own target directory (the ELFs share names), and a global
# CARGO_TARGET_DIR must not move them.
# Panic locations put source paths into flash, so the footprint would depend on where the checkout and
# CARGO_HOME are (40 B more in a clone at /work/ci-clone than at /work/main; the DQN firmware has ~600 B to
# spare): the builds map both to fixed names. (Cargo's `trim-paths` does this, but is not stable in this
# toolchain.) The flags replace .cargo/config.toml's, so its linker script argument is repeated.
rustflags=$(printf '%s\x1f%s\x1f%s' -Clink-arg=-Tlink.x "--remap-path-prefix=$root=/decohere" \
    "--remap-path-prefix=${CARGO_HOME:-$HOME/.cargo}=/cargo-home")
declare -A dirs=([semihosting]="$here/target" [defmt]="$here/target-defmt" [stm32f4]="$here/target-stm32f4")
declare -A features=([semihosting]="" [defmt]="--features defmt" [stm32f4]="--features stm32f4")
for build in semihosting defmt stm32f4; do
    t0=$(date +%s)
    # shellcheck disable=SC2086
    (cd "$here" && CARGO_TARGET_DIR="${dirs[$build]}" CARGO_ENCODED_RUSTFLAGS="$rustflags" cargo build --release ${features[$build]})
    echo "embedded: built the $build firmwares in $(($(date +%s) - t0)) s"
done
elf() { echo "${dirs[$1]}/$target/release/$2"; }
out="$here/target"

# qemu BUILD BIN NAME: runs a firmware under QEMU with instructions counted: semihosting and defmt builds on
# mps2-an386, their lines (decoded, for defmt) in target/qemu-NAME.txt; the stm32f4 build on netduinoplus2 (an
# STM32F405, the same memory map), where only its exit status says anything (its defmt log goes to RTT, which
# only a probe reads; the firmware checks its own RAM budget and fails its exit status when over). The wall
# time and exit status go to target/qemu-NAME.status.
qemu() {
    local build=$1 bin=$2 name=$3
    local start status=0 raw="$out/qemu-$name.raw" text="$out/qemu-$name.txt" board=(-machine mps2-an386 -cpu cortex-m4)
    [ "$build" = stm32f4 ] && board=(-machine netduinoplus2)
    start=$(date +%s.%N)
    timeout "$timeout_s" qemu-system-arm "${board[@]}" -nographic -icount shift=0 \
        -semihosting-config enable=on,target=native -kernel "$(elf "$build" "$bin")" >"$raw" || status=$?
    case $build in
        defmt) defmt-print -e "$(elf "$build" "$bin")" --log-format "{s}" <"$raw" >"$text" || { [ "$status" -ne 0 ] || status=1; } ;;
        semihosting) cp "$raw" "$text" ;;
    esac
    awk -v a="$start" -v b="$(date +%s.%N)" -v s="$status" 'BEGIN { printf "%.1f %d\n", b - a, s }' \
        >"$out/qemu-$name.status"
}

# The DQN runs take minutes; they run side by side (QEMU uses one core each) while the short ones follow.
runs=(dqn dqn-defmt stm32f4-dqn reinforce reinforce-defmt stm32f4-reinforce icount icount-defmt stm32f4-icount)
pids=()
qemu semihosting decohere-embedded-cortex-m dqn &
pids+=($!)
qemu defmt decohere-embedded-cortex-m dqn-defmt &
pids+=($!)
qemu stm32f4 decohere-embedded-cortex-m stm32f4-dqn &
pids+=($!)
for build in semihosting defmt stm32f4; do
    prefix=$([ "$build" = stm32f4 ] && echo stm32f4- || true)
    suffix=$([ "$build" = defmt ] && echo -defmt || true)
    qemu "$build" reinforce "${prefix}reinforce$suffix"
    qemu "$build" icount "${prefix}icount$suffix"
done
wait "${pids[@]}"

failed=0
for name in "${runs[@]}"; do
    read -r wall status <"$out/qemu-$name.status"
    echo "embedded: $name: QEMU exited with $status after $wall s wall time"
    if [ "$status" -ne 0 ]; then
        [ "$status" -eq 124 ] && echo "embedded: $name timed out after $timeout_s s" >&2
        echo "embedded: FAILED: $name did not exit with status 0" >&2
        failed=1
    fi
done
# The summary lines of each run (the Q-values and parameters stay in the files).
for name in dqn reinforce icount; do
    echo "embedded: --- $name (target/qemu-$name.txt)"
    grep -vE '^(Q|QN|P|EP) ' "$out/qemu-$name.txt" || true
done
[ "$failed" -eq 0 ] || exit 1

# Footprints: every ELF against the budget, with its own run's stack peak where it ran under QEMU.
fp=()
for build in semihosting defmt; do
    suffix=$([ "$build" = defmt ] && echo -defmt || true)
    fp+=("$build:decohere-embedded-cortex-m=$(elf "$build" decohere-embedded-cortex-m):$out/qemu-dqn$suffix.txt")
    fp+=("$build:reinforce=$(elf "$build" reinforce):$out/qemu-reinforce$suffix.txt")
done
fp+=("semihosting:icount=$(elf semihosting icount):$out/qemu-icount.txt")
fp+=("defmt:icount=$(elf defmt icount):$out/qemu-icount-defmt.txt")
for bin in decohere-embedded-cortex-m reinforce icount; do
    fp+=("stm32f4:$bin=$(elf stm32f4 "$bin"):")
done
python3 "$here/footprint.py" "${fp[@]}"

cd "$root"
# --workspace, not -p decohere-tests: the same feature set as the README's `cargo test --workspace`, so CI reuses
# that build instead of compiling the runner again (5.5 min on 2 cores). Once per log transport: the defmt
# firmwares print the same lines.
DECOHERE_EMBEDDED_OUTPUT="$out/qemu-dqn.txt" DECOHERE_EMBEDDED_REINFORCE_OUTPUT="$out/qemu-reinforce.txt" \
    cargo test --workspace --test embedded_host -- --include-ignored --nocapture
DECOHERE_EMBEDDED_OUTPUT="$out/qemu-dqn-defmt.txt" DECOHERE_EMBEDDED_REINFORCE_OUTPUT="$out/qemu-reinforce-defmt.txt" \
    cargo test --workspace --test embedded_host qemu_ -- --include-ignored --nocapture
