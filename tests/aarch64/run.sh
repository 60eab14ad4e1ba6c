#!/usr/bin/env bash
# The same bits on aarch64: builds `tests/tests/same_bits.rs` for aarch64-unknown-linux-gnu and runs it under
# qemu-user. It compares the hashes of short training runs with the values committed from x86-64, so it
# passes only if no result depends on the platform's maths. Installs what it needs (Debian's qemu-user and
# the aarch64 cross gcc as linker, the rustup target) when run as root.
set -euo pipefail
cd "$(dirname "$0")/../.."
target=aarch64-unknown-linux-gnu
export PATH="${CARGO_HOME:-$HOME/.cargo}/bin:$PATH"

if ! rustup target list --installed | grep -qx "$target"; then
    echo "aarch64: installing the $target target"
    rustup target add "$target"
fi
if ! command -v qemu-aarch64 >/dev/null 2>&1 || ! command -v aarch64-linux-gnu-gcc >/dev/null 2>&1; then
    echo "aarch64: installing qemu-user and gcc-aarch64-linux-gnu"
    if [ "$(id -u)" -ne 0 ]; then
        echo "aarch64: qemu-aarch64 or aarch64-linux-gnu-gcc is missing and this is not root:" \
            "apt-get install qemu-user gcc-aarch64-linux-gnu libc6-dev-arm64-cross" >&2
        exit 1
    fi
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        qemu-user gcc-aarch64-linux-gnu libc6-dev-arm64-cross
fi
echo "aarch64: $(qemu-aarch64 --version | head -n 1)"

export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L /usr/aarch64-linux-gnu"
# Every run of same_bits.rs is a 3- or 4-qubit model: compiling the runner's models for 1–4 qubits only
# (std-runner/src/model/qubits.rs) leaves those sizes' code as it is and takes most of the cross build away.
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUSTFLAGS="--cfg decohere_small_models"
t0=$(date +%s)
cargo test -p decohere-tests --test same_bits --target "$target" -- --nocapture
echo "aarch64: built and ran in $(( $(date +%s) - t0 )) s"
