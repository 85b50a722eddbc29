#!/usr/bin/env bash
# A sharded datagrace release on Slurm (docs/scaling.md). Submitted twice: as an array of
# N shard tasks, then as the merge, which runs once every task has succeeded:
#
#   export RAW=/shared/raw SHARDS=/shared/shards OUT=/shared/releases VERSION=1.2.0
#   N=100
#   shards=$(sbatch --parsable --array=0-$((N-1)) deploy/slurm/release.sbatch)
#   sbatch --dependency=afterok:$shards deploy/slurm/release.sbatch
#
# RAW, SHARDS and OUT must be on storage every node mounts at the same path (or give the
# merge RAW_ON_MERGE_NODE). A task computes the users at positions ≡ K (mod N) of the
# sorted user list; the merge checks all N shards and seals OUT/datagrace-$VERSION,
# byte-identical to `datagrace release` on one machine. A failed task fails the array,
# and afterok keeps the merge from running; re-submit the failed index alone
# (--array=K) and the merge after it: a failed shard leaves nothing behind.
#SBATCH --job-name=datagrace-release
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=datagrace-%A_%a.log
set -euo pipefail

datagrace=${DATAGRACE:-datagrace}
: "${RAW:?set RAW to the raw study directory}"
: "${SHARDS:?set SHARDS to the shard directory on shared storage}"
: "${VERSION:?set VERSION to the release version X.Y.Z}"
# Every document carries this date; one value for all tasks keeps them alike.
export SOURCE_DATE_EPOCH=${SOURCE_DATE_EPOCH:?set SOURCE_DATE_EPOCH (seconds since 1970) for the release date}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-${RAYON_NUM_THREADS:-2}}

if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  exec "$datagrace" release "$RAW" --version "$VERSION" \
    --shard "$SLURM_ARRAY_TASK_ID/${SLURM_ARRAY_TASK_COUNT:?not an array job}" --out "$SHARDS"
else
  : "${OUT:?set OUT to the directory of releases}"
  exec "$datagrace" merge "$SHARDS" --version "$VERSION" --out "$OUT" \
    --raw "${RAW_ON_MERGE_NODE:-$RAW}"
fi
