#!/bin/bash
# The merge/verify step after a job array: check that every scenario under OUT is
# complete (every chunk present, each footer matching the plan: config hash, index range,
# rows; each chunk's contents matching its content checksum, the one `stoop info` and a
# resumed sweep check; an unreadable or failing chunk is named as damaged and counted as
# missing; no leftover temporaries), write the manifest where the shards left none, and
# name the array tasks to resubmit otherwise (a resubmitted task sets the damaged chunk
# aside in _quarantine/ and recomputes it). Exit 0: complete; 1: chunks missing; 2: not a
# stoop results directory.
#
#   scripts/slurm/verify.sh results 32                  # by hand, M = 32 shards
#   sbatch --dependency=afterany:$ARRAY_JOB_ID scripts/slurm/verify.sh results 32
#   (scripts/slurm/submit.sh does both submissions)
#
# The dataset needs no merging: its chunk files already form one Hive-partitioned Parquet
# dataset (`pyarrow.dataset.dataset(OUT, partitioning="hive")`). `stoop info OUT` shows
# the same facts for people; this script is the check a pipeline can depend on.
#SBATCH --job-name=stoop-verify
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:30:00
#SBATCH --output=stoop-verify-%j.log
set -euo pipefail

OUT=${1:?usage: verify.sh OUT [M]}
M=${2:-}

if [[ -n "${STOOP_VENV:-}" ]]; then
  # shellcheck disable=SC1091
  source "$STOOP_VENV/bin/activate"
fi

stoop info --quick "$OUT"   # for the log; the check below reads every chunk once

python - "$OUT" "$M" <<'PY'
import sys

from stoop.errors import StoopError
from stoop.store import find_scenarios

out, shards = sys.argv[1], int(sys.argv[2]) if sys.argv[2] else None
try:
    stores = find_scenarios(out)
    infos = [s.describe() for s in stores]  # every footer against the plan, every checksum
except StoopError as exc:
    print(f"verify: {exc}", file=sys.stderr)
    sys.exit(2)
if not infos:
    print(f"verify: {out}: no stoop scenario directories", file=sys.stderr)
    sys.exit(2)
bad = 0
for store, d in zip(stores, infos):
    name = d["identity"]["name"]
    for dm in d["damaged"]:  # counted as missing: the next run sets it aside and reruns it
        print(f"verify: {name}: damaged chunk {dm['chunk']}: {dm['path']} ({dm['reason']})")
    if d["missing"]:
        bad += 1
        tasks = sorted({c % shards for c in d["missing"]}) if shards else None
        print(f"verify: {name}: {len(d['missing'])} of {d['identity']['n_chunks']} chunks "
              f"missing ({d['missing_text']})")
        if tasks is not None:
            # sweep-array.sh takes M from SLURM_ARRAY_TASK_COUNT, so resubmit the whole
            # array (tasks with nothing left exit at once), or run single shards by hand.
            print(f"  shards with work left: {', '.join(map(str, tasks))} of {shards}")
            print(f"  resubmit: sbatch --array=0-{shards - 1} scripts/slurm/sweep-array.sh "
                  f"CONFIG {out}")
            print(f"  or one shard: stoop worker CONFIG --out {out} --shard {tasks[0]}/{shards}")
        continue
    if d["temporaries"]:
        print(f"verify: {name}: complete; {len(d['temporaries'])} stray temporaries "
              "(killed writes, hidden from readers; the next run removes them)")
    if not d["manifest"]:
        store.finalize()  # every shard ended before the last chunk landed
    print(f"verify: {name}: complete, {d['rows']:,} rows, manifest written")
sys.exit(1 if bad else 0)
PY
