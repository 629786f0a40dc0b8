"""One scenario on Dask workers that dask-jobqueue submits as SLURM jobs (an example).

dask-jobqueue is not a stoop dependency; install it next to stoop's Dask extra::

    pip install 'stoop[dask]' 'dask-jobqueue>=0.8.1'

Run it on a login node (or in a small long-running job): it starts the Dask scheduler
here, submits worker jobs, runs the sweep and stops the workers at the end::

    python scripts/slurm/dask_slurm.py configs/baseline-jinking.toml --out /scratch/$USER/res \
        --jobs 16 --cores 8 --walltime 04:00:00 --queue compute

Each SLURM job holds one Dask worker with one Dask thread (nthreads = 1) and `--cores`
numba threads (NUMBA_NUM_THREADS and stoop's --threads), so numba's threading layer is
never entered by two threads at once and the job's cores are all used by the kernel.
The output directory must be on a file system the compute nodes share, at the same path
(or pass --return-tables: the workers send chunks back and this process writes them).
Rerunning the same command resumes; `stoop info OUT` shows what is there. Instead of
this script, `stoop sweep CONFIG --scheduler tcp://HOST:PORT --threads 8` can use any
Dask cluster that is already running (see docs/cluster.md).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from dask.distributed import Client
from dask_jobqueue import SLURMCluster

from stoop.config import load_scenario
from stoop.distributed import DaskSweep
from stoop.sweep import Sweep


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("config", type=Path)
    p.add_argument("--out", type=Path, required=True, help="results directory (shared)")
    p.add_argument("--jobs", type=int, default=8, help="SLURM jobs = Dask workers")
    p.add_argument("--cores", type=int, default=8, help="cores per job = numba threads")
    p.add_argument("--memory", default="4GB", help="memory per job")
    p.add_argument("--walltime", default="04:00:00")
    p.add_argument("--queue", default=None, help="SLURM partition")
    p.add_argument("--account", default=None)
    p.add_argument("--return-tables", action="store_true")
    a = p.parse_args()

    cluster = SLURMCluster(
        cores=1,  # Dask threads per worker: one kernel call at a time per process
        processes=1,
        job_cpu=a.cores,  # what SLURM books (--cpus-per-task): the numba threads
        memory=a.memory,
        walltime=a.walltime,
        queue=a.queue,
        account=a.account,
        job_script_prologue=[
            f"export NUMBA_NUM_THREADS={a.cores}",
            # node-local numba cache: each node compiles once, no shared-FS cache races
            "export NUMBA_CACHE_DIR=${TMPDIR:-/tmp}/stoop-numba-$SLURM_JOB_ID",
        ],
        # SLURM sends SIGTERM before the walltime; the nanny then closes the worker and
        # Dask reruns its chunk on another worker.
        job_extra_directives=["--signal=TERM@120"],
    )
    print(cluster.job_script())
    cluster.scale(jobs=a.jobs)
    with cluster, Client(cluster) as client:
        sc = load_scenario(a.config, {"out": str(a.out)})
        sw = Sweep(sc)
        print(f"{sc.name}: {len(sw.todo)} of {sc.n_chunks} chunks to do; "
              f"waiting for a first worker ({client.dashboard_link})")
        client.wait_for_workers(1)
        dsw = DaskSweep(sw, client, threads=a.cores, return_tables=a.return_tables)
        t0, done = time.perf_counter(), 0
        for rep in dsw.run():
            done += rep.engagements
            rate = done / (time.perf_counter() - t0)
            print(f"chunk {rep.chunk} done: {done:,}/{sw.todo_engagements + done:,} "
                  f"engagements this session, {rate:,.1f} eng/s", flush=True)
        print("dataset complete" if sw.complete else "not complete: rerun to resume")


if __name__ == "__main__":
    main()
