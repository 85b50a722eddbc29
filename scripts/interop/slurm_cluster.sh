#!/usr/bin/env bash
# deploy/slurm/release.sbatch on a real single-node Slurm (Debian's slurm-wlm and munge),
# as docs/scaling.md tells a user to run it. Needs root (it starts munged, slurmctld and
# slurmd itself: there is no systemd) and the packages slurm-wlm and munge.
#
#   1. the array of N fit tasks, the afterok array of N mesh tasks, the afterok array of N
#      labels tasks and the afterok merge: byte-identical to the golden release;
#   2. a lone index submitted without DATAGRACE_SHARDS: refused, naming DATAGRACE_SHARDS;
#   3. a mesh task made to fail: its array fails, the labels array is held
#      (DependencyNeverSatisfied); then the recovery: scancel the labels array and the
#      merge, re-run the index alone with DATAGRACE_SHARDS, the labels array afterok on the
#      re-run and the merge afterok on it: byte-identical again.
#
# usage: slurm_cluster.sh DATAGRACE_BINARY
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(realpath "$1")
script=$root/deploy/slurm/release.sbatch
golden=$root/tests/golden/release-1.0.0.sha256
n=3
work=$(mktemp -d /tmp/datagrace-slurm.XXXXXX)
chmod 755 "$work"
failures=0

check() { # check OK WHAT
  if [ "$1" = 0 ]; then echo "ok   $2"; else echo "FAIL $2"; failures=$((failures + 1)); fi
}

start_cluster() {
  local host
  host=$(hostname -s)
  mkdir -p /run/munge /var/log/munge /var/lib/munge /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
  chown munge:munge /run/munge /var/log/munge /var/lib/munge
  pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
  cat >/etc/slurm/slurm.conf <<CONF
ClusterName=datagrace-ci
SlurmctldHost=$host
AuthType=auth/munge
SlurmUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
MinJobAge=3600
NodeName=$host CPUs=$(nproc) RealMemory=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512)) State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
  pgrep -x slurmctld >/dev/null || slurmctld
  pgrep -x slurmd >/dev/null || slurmd
  for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qx idle && return 0
    sleep 1
  done
  echo "Slurm did not come up:"; tail -20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log
  exit 1
}

job_state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -1 | cut -d= -f2; }
job_reason() { scontrol show job "$1" 2>/dev/null | grep -o 'Reason=[A-Za-z_]*' | head -1 | cut -d= -f2; }

# Waits until every task of job $1 has left PENDING/RUNNING; prints the states seen.
wait_done() {
  for _ in $(seq 600); do
    if ! scontrol show job "$1" 2>/dev/null | grep -qE 'JobState=(PENDING|RUNNING|CONFIGURING|COMPLETING)'; then
      scontrol show job "$1" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr '\n' ' '
      return 0
    fi
    sleep 1
  done
  echo "job $1 did not finish"; return 1
}

# sbatch with the study's environment; prints the job id.
submit() { # submit CASE SBATCH_OPTIONS...
  local case=$1; shift
  (cd "$work/$case" && RAW=$work/raw SHARDS=$work/$case/shards OUT=$work/$case/releases \
    VERSION=1.0.0 SOURCE_DATE_EPOCH=1797120000 DATAGRACE=$bin \
    sbatch --parsable --cpus-per-task=1 --mem=1G "$@" "$script")
}

same_as_golden() { cmp -s "$work/$1/releases/datagrace-1.0.0/SHA256SUMS" "$golden"; }

started=$SECONDS
start_cluster
echo "ok   Slurm up in $((SECONDS - started)) s ($(sinfo --version))"
"$bin" synth "$work/raw" --participants 3 --seconds 3 --seed 0 >/dev/null
mkdir -p "$work"/{whole,lone,failed}

# 1. The three arrays and the afterok merge.
t0=$SECONDS
fit=$(submit whole --array=0-$((n - 1)))
array=$(submit whole --array=0-$((n - 1)) --dependency=afterok:"$fit" --export=ALL,DATAGRACE_PHASE=mesh)
labels=$(submit whole --array=0-$((n - 1)) --dependency=afterok:"$array" --export=ALL,DATAGRACE_PHASE=labels)
merge=$(submit whole --dependency=afterok:"$labels" --job-name=datagrace-merge --output=datagrace-merge-%j.log)
wait_done "$fit" >/dev/null && wait_done "$array" >/dev/null && wait_done "$labels" >/dev/null && wait_done "$merge" >/dev/null
check "$([ "$(job_state "$merge")" = COMPLETED ]; echo $?)" "fit array $fit, mesh array $array, labels array $labels (0-$((n - 1))) then merge $merge: completed"
check "$(same_as_golden whole; echo $?)" "the Slurm release is byte-identical to the golden release ($((SECONDS - t0)) s)"
check "$([ -f "$work/whole/datagrace-merge-$merge.log" ] && [ -f "$work/whole/datagrace-shard-${array}_0.log" ]; echo $?)" \
  "logs datagrace-shard-${array}_K.log and datagrace-merge-$merge.log"

# 2. A lone index without DATAGRACE_SHARDS.
lone=$(submit lone --array=1)
wait_done "$lone" >/dev/null
log=$work/lone/datagrace-shard-${lone}_1.log
check "$([ "$(job_state "$lone")" = FAILED ] && grep -q 'Set DATAGRACE_SHARDS=N' "$log"; echo $?)" \
  "--array=1 alone is refused naming DATAGRACE_SHARDS: $(head -c 160 "$log")…"
check "$([ ! -e "$work/lone/shards/shard-0-of-1" ]; echo $?)" "and computes no shard-0-of-1"

# 3. A failed mesh task, the held labels array and merge, the recovery.
t0=$SECONDS
mkdir -p "$work/failed/shards/mesh-1-of-$n" # in the way: a task never overwrites a shard
fit=$(submit failed --array=0-$((n - 1)))
array=$(submit failed --array=0-$((n - 1)) --dependency=afterok:"$fit" --export=ALL,DATAGRACE_PHASE=mesh)
labels=$(submit failed --array=0-$((n - 1)) --dependency=afterok:"$array" --export=ALL,DATAGRACE_PHASE=labels)
merge=$(submit failed --dependency=afterok:"$labels" --job-name=datagrace-merge --output=datagrace-merge-%j.log)
wait_done "$fit" >/dev/null
wait_done "$array" >/dev/null
for _ in $(seq 30); do [ "$(job_reason "$labels")" = DependencyNeverSatisfied ] && break; sleep 1; done
check "$([ "$(job_state "${array}_1")" = FAILED ]; echo $?)" "task 1 of $array fails: $(head -c 160 "$work/failed/datagrace-shard-${array}_1.log")…"
check "$([ "$(job_state "$labels")" = PENDING ] && [ "$(job_reason "$labels")" = DependencyNeverSatisfied ]; echo $?)" \
  "labels array $labels is held: $(job_state "$labels") ($(job_reason "$labels"))"
scancel "$labels" "$merge"
rmdir "$work/failed/shards/mesh-1-of-$n"
rerun=$(submit failed --array=1 --export=ALL,DATAGRACE_SHARDS=$n,DATAGRACE_PHASE=mesh)
labels=$(submit failed --array=0-$((n - 1)) --dependency=afterok:"$rerun" --export=ALL,DATAGRACE_PHASE=labels)
merge=$(submit failed --dependency=afterok:"$labels" --job-name=datagrace-merge --output=datagrace-merge-%j.log)
wait_done "$rerun" >/dev/null && wait_done "$labels" >/dev/null && wait_done "$merge" >/dev/null
check "$([ "$(job_state "$merge")" = COMPLETED ]; echo $?)" "re-run $rerun (--array=1, DATAGRACE_SHARDS=$n, DATAGRACE_PHASE=mesh), labels array $labels, then merge $merge: completed"
check "$(same_as_golden failed; echo $?)" "the recovered release is byte-identical to the golden release ($((SECONDS - t0)) s)"

echo "Slurm checks: $((SECONDS - started)) s in all, $failures failure(s)"
if [ "$failures" = 0 ]; then rm -rf "$work"; fi
exit $((failures > 0))
