#!/bin/bash
# Submit one scenario as a job array of M shards plus the verify step, which runs when
# every array task has ended (however it ended) and reports missing chunks.
#
#   scripts/slurm/submit.sh configs/baseline-jinking.toml results 32 [extra sbatch args]
#
# Rerunning the same line after a failure or timeout resumes: finished chunks are skipped.
set -euo pipefail

CONFIG=${1:?usage: submit.sh CONFIG.toml OUT M [sbatch args...]}
OUT=${2:?usage: submit.sh CONFIG.toml OUT M [sbatch args...]}
M=${3:?usage: submit.sh CONFIG.toml OUT M [sbatch args...]}
shift 3
HERE=$(cd "$(dirname "$0")" && pwd)

array=$(sbatch --parsable --array=0-$((M - 1)) "$@" "$HERE/sweep-array.sh" "$CONFIG" "$OUT")
array=${array%%;*}  # --parsable prints "jobid[;cluster]"
verify=$(sbatch --parsable --dependency=afterany:"$array" "$HERE/verify.sh" "$OUT" "$M")
echo "array job $array ($M shards of $CONFIG into $OUT); verify job ${verify%%;*}"
echo "watch: squeue -j $array; afterwards: cat stoop-verify-${verify%%;*}.log"
