#!/usr/bin/env bash
# Builds the Cortex-M4F demo, prints its footprint, runs it on QEMU's mps2-an386 board and checks what it
# printed against the same computation on the host (tests/tests/embedded_host.rs).
#
# Installs what is missing: the thumbv7em-none-eabihf target (rustup) and qemu-system-arm (Debian's package,
# as root). Fails if the build fails, QEMU does not exit 0 within the timeout, or the host disagrees.
#
# Environment:
#   EMBEDDED_TIMEOUT            seconds QEMU may run (default 300; the run takes ~100 s here)
#   EMBEDDED_FOOTPRINT_STRICT   1: also fail when flash > 64 KiB or RAM incl. stack > 32 KiB (default: report)
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
target=thumbv7em-none-eabihf
export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"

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

# The demo has its own workspace and target directory: keep a global CARGO_TARGET_DIR from moving its ELF.
t0=$(date +%s)
(cd "$here" && CARGO_TARGET_DIR="$here/target" cargo build --release)
echo "embedded: built the firmware in $(($(date +%s) - t0)) s"
elf="$here/target/$target/release/decohere-embedded-cortex-m"
output="$here/target/qemu-output.txt"

start=$(date +%s.%N)
status=0
timeout "${EMBEDDED_TIMEOUT:-300}" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
    -semihosting-config enable=on,target=native -kernel "$elf" >"$output" || status=$?
wall=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
# The run's summary (every line but the 64 + 64 Q-values and 96 parameters, which stay in the file).
grep -vE '^(Q|QN|P) ' "$output" || true
echo "embedded: QEMU exited with $status after $wall s wall time; full output in $output"
if [ "$status" -ne 0 ]; then
    [ "$status" -eq 124 ] && echo "embedded: QEMU timed out" >&2
    echo "embedded: FAILED: the firmware did not exit with status 0" >&2
    exit 1
fi

python3 "$here/footprint.py" "$elf" "$output"

cd "$root"
# --workspace, not -p decohere-tests: the same feature set as the README's `cargo test --workspace`, so CI reuses
# that build instead of compiling the runner again (5.5 min on 2 cores).
DECOHERE_EMBEDDED_OUTPUT="$output" cargo test --workspace --test embedded_host -- --include-ignored --nocapture
