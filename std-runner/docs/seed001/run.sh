#!/usr/bin/env bash
# Seed 001's final agents on this machine: `run.sh PRESET SEED...` trains `decohere train --preset PRESET
# --seed S` into results/seed001/PRESET-seedS/ (summary.json, curve.csv, checkpoint.json); then
# `summarize.py` tabulates every run there and copies each run's summary and curve beside itself.
# NOISE=P (e.g. NOISE=0.001 for 0.1 %) trains under the seed001 sweep's noise instead — per-moment
# depolarizing of probability P, exact density-matrix estimator — into PRESET-pP-seedS/.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
bin=${DECOHERE_BIN:-$root/target/release/decohere}
out=${SEED001_RUNS:-$root/results/seed001}
preset=$1
shift
# A preset with a file here (the same configuration; a runner test checks they are equal) trains from the file.
what=(--preset "$preset")
[ -f "$here/$preset.toml" ] && what=(--config "$here/$preset.toml")
name=$preset
if [ -n "${NOISE:-}" ]; then
    what+=(--noise "$NOISE" --placement per-moment --channel depolarize --estimator exact)
    name=$preset-p$NOISE
fi
for s in "$@"; do
    "$bin" train "${what[@]}" --seed "$s" --out "$out/$name-seed$s" --quiet > /dev/null
done
