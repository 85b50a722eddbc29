#!/usr/bin/env bash
# A sharded datagrace release on Slurm (docs/scaling.md). Submitted four times: an array of
# N fit tasks (take, QC, angles, fROM fit), an array of N mesh tasks (each user's fROM on
# the Θ_bound mesh, which every mesh task reduces from the N fit shards), an array of N
# labels tasks (each user's labels at Θ_union, which every labels task ORs from the N mesh
# shards), then the merge (the tables, the splits, the seal), each held until the one
# before has succeeded:
#
#   export RAW=/shared/raw SHARDS=/shared/shards OUT=/shared/releases VERSION=1.2.0
#   N=100
#   fit=$(sbatch --parsable --array=0-$((N-1)) deploy/slurm/release.sbatch)
#   mesh=$(sbatch --parsable --array=0-$((N-1)) --dependency=afterok:$fit \
#     --export=ALL,DATAGRACE_PHASE=mesh deploy/slurm/release.sbatch)
#   labels=$(sbatch --parsable --array=0-$((N-1)) --dependency=afterok:$mesh \
#     --export=ALL,DATAGRACE_PHASE=labels deploy/slurm/release.sbatch)
#   sbatch --dependency=afterok:$labels --job-name=datagrace-merge \
#     --output=datagrace-merge-%j.log deploy/slurm/release.sbatch
#
# RAW, SHARDS and OUT must be on storage every node mounts at the same path (or give the
# merge RAW_ON_MERGE_NODE). Task K computes the users at positions ≡ K (mod N) of the
# sorted user list; the merge checks the three phases of all N shards and seals
# OUT/datagrace-$VERSION, byte-identical to `datagrace release` on one machine. N is the
# array's size when the array is a whole 0…N-1 range; any other array (one index re-run, a
# sparse list) must say N in DATAGRACE_SHARDS. A failed task fails its array and leaves
# nothing behind; afterok then holds what follows for ever. Recover (docs/scaling.md,
# "When a task fails"): scancel what is held, re-run index K of the failed phase alone,
#
#   rerun=$(sbatch --parsable --array=K \
#     --export=ALL,DATAGRACE_SHARDS=N[,DATAGRACE_PHASE=mesh|labels] deploy/slurm/release.sbatch)
#
# and submit again, afterok on the re-run, what was cancelled.
#SBATCH --job-name=datagrace-release
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=datagrace-shard-%A_%a.log
set -euo pipefail

datagrace=${DATAGRACE:-datagrace}
: "${RAW:?set RAW to the raw study directory}"
: "${SHARDS:?set SHARDS to the shard directory on shared storage}"
: "${VERSION:?set VERSION to the release version X.Y.Z}"
# Every document carries this date; one value for all tasks keeps them alike.
export SOURCE_DATE_EPOCH=${SOURCE_DATE_EPOCH:?set SOURCE_DATE_EPOCH (seconds since 1970) for the release date}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-${RAYON_NUM_THREADS:-2}}

# N: DATAGRACE_SHARDS, or the size of an array that is exactly 0…N-1.
shard_count() {
  if [ -n "${DATAGRACE_SHARDS:-}" ]; then
    echo "$DATAGRACE_SHARDS"
    return
  fi
  local count=${SLURM_ARRAY_TASK_COUNT:?not an array job} min=${SLURM_ARRAY_TASK_MIN:-0}
  local max=${SLURM_ARRAY_TASK_MAX:-$((count - 1))}
  if [ "$min" != 0 ] || [ "$count" != $((max + 1)) ]; then
    echo "error: array job $SLURM_ARRAY_JOB_ID has $count task(s), indices $min…$max: not the whole" \
      "range 0…N-1, so its size is not the shard count N. Set DATAGRACE_SHARDS=N to re-run" \
      "shard K of N: sbatch --array=K --export=ALL,DATAGRACE_SHARDS=N deploy/slurm/release.sbatch" >&2
    exit 1
  fi
  echo "$count"
}

if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  n=$(shard_count)
  exec "$datagrace" release "$RAW" --version "$VERSION" \
    --shard "$SLURM_ARRAY_TASK_ID/$n" --phase "${DATAGRACE_PHASE:-fit}" --out "$SHARDS"
else
  : "${OUT:?set OUT to the directory of releases}"
  exec "$datagrace" merge "$SHARDS" --version "$VERSION" --out "$OUT" \
    --raw "${RAW_ON_MERGE_NODE:-$RAW}"
fi
