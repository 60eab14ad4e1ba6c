#!/usr/bin/env bash
# The Optuna search behind the `seed003-cartpole*-tuned` presets. For each of seed 003's CartPole agents
# (VQC, MLP 13, MLP (9, 4)): trials of `python -m decohere.tune` on CartPole-v0 (tuning seeds 1000–1002,
# kept apart from the evaluation seeds 0–19; 1 000 episodes each, no stop rule; scored by the mean of 100
# greedy episodes per seed on v0; median pruner; TPE sampler seed 0): 40 for the VQC and the MLP, whose best
# trials reach the maximum 200 on every tuning seed, and 100 for MLP (9, 4), whose best was 167 after 40 (the
# study resumed from 40 to 100 trials, 182 then; the loop repeats that, since a resumed study's sampler
# restarts from its seed). All studies live in one SQLite file, so a killed search resumes where it stopped. Writes PRESET.json (the best trial: the runner's tuned presets
# read it) and trials.csv (every trial) here. Needs the Python package and Optuna:
#   python -m venv .venv && .venv/bin/pip install -r python/requirements-test.txt ./python
#   PYTHON=.venv/bin/python bash std-runner/docs/seed003-cartpole-tuning/run.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
py=${PYTHON:-python3}
db=${TUNING_DB:-$root/results/seed003-cartpole-tuning.db}
mkdir -p "$(dirname "$db")"
for run in seed003-cartpole:40 seed003-cartpole-mlp:40 seed003-cartpole-mlp2:40 seed003-cartpole-mlp2:100; do
    preset=${run%:*}
    "$py" -m decohere.tune --preset "$preset" --trials "${run#*:}" --seeds 3 --env decohere/CartPole-v0 \
        --sampler-seed 0 --storage "sqlite:///$db" --out "$here/$preset.json"
done
"$py" "$here/trials.py" "sqlite:///$db" > "$here/trials.csv"
