#!/usr/bin/env bash
# A real Slurm run of std-runner/slurm/sweep.sbatch: installs Debian's slurm-wlm and munge (as root, when
# missing), starts munged, slurmctld and slurmd for one node on this machine, submits the sbatch file as a job
# array over the `tiny` preset (4 shards) and a merge job that depends on it, waits, and checks that the merged
# results equal an unsharded run cell for cell (tests/repro/compare_runs.py). Stops the daemons on exit.
#
#   bash tests/slurm/run.sh            # needs target/release/decohere (cargo build --release)
#   DECOHERE_BIN=target/debug/decohere bash tests/slurm/run.sh     # another build (CI: the tests' one)
#
# Everything it writes goes to a temporary directory ($SLURM_TEST_DIR to keep it); /etc/slurm/slurm.conf
# and /etc/munge/munge.key are written only when missing.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$(realpath "${DECOHERE_BIN:-$root/target/release/decohere}")"
shards=4
preset=tiny
[ -x "$bin" ] || { echo "slurm: $bin is missing: cargo build --release (or set DECOHERE_BIN)" >&2; exit 1; }

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "slurm: slurm-wlm or munge is missing and this is not root: apt-get install slurm-wlm munge" >&2
        exit 1
    fi
    echo "slurm: installing slurm-wlm and munge"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge
fi
echo "slurm: $(slurmctld -V)"

work="${SLURM_TEST_DIR:-$(mktemp -d /tmp/decohere-slurm.XXXXXX)}"
mkdir -p "$work"/{spool/ctld,spool/d,log,run}
node="$(hostname -s)"
cpus="$(nproc)"
mem_mb="$(awk '/MemTotal/ { print int($2 / 1024) - 512 }' /proc/meminfo)"

# One node, no cgroups (containers here have none to delegate): Linux process tracking, no task plugin.
conf="$work/slurm.conf"
cat > "$conf" <<CONF
ClusterName=decohere-test
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$conf"

# munge: a key of its own unless the machine has one.
munge_key=/etc/munge/munge.key
if [ ! -s "$munge_key" ]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom of="$munge_key" bs=1024 count=1 status=none
    chmod 400 "$munge_key"
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
munged_pid=""
cleanup() {
    set +e
    [ -f "$work/run/slurmd.pid" ] && kill "$(cat "$work/run/slurmd.pid")" 2>/dev/null
    [ -f "$work/run/slurmctld.pid" ] && kill "$(cat "$work/run/slurmctld.pid")" 2>/dev/null
    [ -n "$munged_pid" ] && kill "$munged_pid" 2>/dev/null
    sleep 1
    [ -n "${SLURM_TEST_DIR:-}" ] || rm -rf "$work"
}
trap cleanup EXIT
if ! munge -n >/dev/null 2>&1; then
    munged --force --foreground --socket=/run/munge/munge.socket.2 > "$work/log/munged.log" 2>&1 &
    munged_pid=$!
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
fi
munge -n | unmunge >/dev/null || { echo "slurm: munge does not work" >&2; exit 1; }

slurmctld -f "$conf"
slurmd -f "$conf"
for _ in $(seq 100); do
    state="$(sinfo -h -n "$node" -o %T 2>/dev/null || true)"
    [ "$state" = idle ] && break
    sleep 0.2
done
echo "slurm: node $node is ${state:-unreachable} ($(sinfo -h -o '%P %D %c'))"
[ "$state" = idle ] || { tail -n 20 "$work"/log/*.log >&2; exit 1; }

# The jobs run in $work/jobs, where target/release/decohere is the binary under test: the sbatch file's
# relative paths hold there, as on a cluster's login node after `cargo build --release`.
jobs="$work/jobs"
mkdir -p "$jobs/target/release"
ln -sfn "$bin" "$jobs/target/release/decohere"
t0=$(date +%s)
array=$(sbatch --parsable --chdir="$jobs" --array=1-$shards --cpus-per-task=1 --mem=1G \
    "$root/std-runner/slurm/sweep.sbatch" "$preset")
merge=$(sbatch --parsable --chdir="$jobs" --dependency=afterok:"$array" --mem=1G --output=merge-%j.out \
    --wrap "target/release/decohere merge --out results/$preset results/$preset-shard-*")
echo "slurm: submitted array $array ($shards tasks) and merge $merge"
while squeue -h -j "$array,$merge" 2>/dev/null | grep -q .; do sleep 1; done
echo "slurm: jobs finished in $(( $(date +%s) - t0 )) s"
for k in $(seq $shards); do
    [ -s "$jobs/results/$preset-shard-$k/runs.jsonl" ] || {
        echo "slurm: shard $k wrote no results" >&2; cat "$jobs"/decohere-*_"$k".out >&2 || true; exit 1; }
done
[ -s "$jobs/results/$preset/runs.jsonl" ] || { echo "slurm: the merge job wrote nothing" >&2; cat "$jobs"/merge-*.out >&2; exit 1; }

"$bin" sweep --preset "$preset" --out "$work/unsharded" --quiet
python3 "$root/tests/repro/compare_runs.py" "$work/unsharded/runs.jsonl" "$jobs/results/$preset/runs.jsonl" | tee "$work/compare.txt"
grep -q " 0 differences" "$work/compare.txt" || { echo "slurm: merged results differ from the unsharded run" >&2; exit 1; }
cells=$(wc -l < "$jobs/results/$preset/runs.jsonl")
echo "slurm: ok ($(( $(date +%s) - t0 )) s): $shards array tasks under slurmctld/slurmd, merged $cells cells equal the unsharded run"
