#!/bin/bash
# A decohere sweep as a Slurm job array: task K of N runs shard K/N into its own directory; a final job merges.
#
#   cargo build --release                                   # once, on the login node
#   sbatch --array=1-16 std-runner/slurm/sweep.sbatch seed003
#   sbatch --dependency=afterok:<array job id> --wrap \
#       "target/release/decohere merge --out results/seed003 results/seed003-shard-*"
#
#SBATCH --job-name=decohere-sweep
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=04:00:00
#SBATCH --output=decohere-%A_%a.out
# A preempted task goes back in the queue and continues where it stopped.
#SBATCH --requeue
set -euo pipefail
preset=${1:-seed003}
k=${SLURM_ARRAY_TASK_ID:?run this as a job array (sbatch --array=1-N)}
n=${SLURM_ARRAY_TASK_COUNT:?run this as a job array (sbatch --array=1-N)}
# Resumable: a requeued or restarted task skips the cells its shard already finished and continues the
# cells it was training from their state in cells/ (saved every 30 s of a cell's training), to the same results.
exec target/release/decohere sweep --preset "$preset" --shard "$k/$n" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "results/$preset-shard-$k" --quiet
