#!/bin/bash
# One scenario as a SLURM job array: task I of M runs the chunks c = I (mod M) of
# CONFIG into OUT; together the M tasks write exactly the full dataset. Requeued or
# rerun tasks resume (finished chunks are skipped), so resubmitting the same array
# after a failure or timeout completes the dataset.
#
#   sbatch --array=0-31 scripts/slurm/sweep-array.sh configs/baseline-jinking.toml results
#   sbatch --array=0-31 --export=ALL,STOOP_VENV=$HOME/stoop/.venv scripts/slurm/sweep-array.sh ...
#
# The array size is the shard count M (it must be the same every time you submit; the
# array must start at 0). Afterwards: `stoop info results`.
#SBATCH --job-name=stoop-sweep
#SBATCH --cpus-per-task=8
#SBATCH --mem=2G
#SBATCH --time=12:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
#SBATCH --output=stoop-%A_%a.log
set -euo pipefail

CONFIG=${1:?usage: sbatch --array=0-(M-1) sweep-array.sh CONFIG.toml [OUT]}
OUT=${2:-}

if [[ -n "${STOOP_VENV:-}" ]]; then
  # shellcheck disable=SC1091
  source "$STOOP_VENV/bin/activate"
fi
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=0-(M-1) ...}"
if [[ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ]]; then
  echo "the array must start at 0 (task ids are the shard numbers)" >&2
  exit 2
fi
M=${SLURM_ARRAY_TASK_COUNT:?}

# One numba cache per node-local job, not a shared file system race.
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-${TMPDIR:-/tmp}/stoop-numba-$SLURM_JOB_ID}

args=(worker "$CONFIG" --shard "$SLURM_ARRAY_TASK_ID/$M" --threads "${SLURM_CPUS_PER_TASK:-1}")
[[ -n "$OUT" ]] && args+=(--out "$OUT")

# `stoop worker` treats SIGTERM (sent 120 s before the time limit by --signal, or by
# scancel) like Ctrl-C: it finishes the running kernel call, drops the unfinished chunk
# and exits 143; the next submission resumes. exec keeps stoop as the signalled process.
exec stoop "${args[@]}"
