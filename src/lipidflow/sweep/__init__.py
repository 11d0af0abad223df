"""Parameter sweeps on dask.distributed: ``lipidflow sweep SWEEP.toml``.

The sweep file names a base config and lists values under quoted dotted keys::

    base = "case.toml"                 # relative to the sweep file
    [sweep]
    "model.kappa" = [0.1, 0.2]
    "time.dt" = [1e-2, 5e-3]

The Cartesian product of the lists gives the runs. Each run is ``lipidflow run base --set k=v ...`` in its own
folder ``OUT/<name>`` (``name`` = ``key=value`` pairs sorted by key and joined by ``__``, sanitised for the
file system), executed as a subprocess by a dask task, so a crashing simulation cannot take a worker down.
``OUT/sweep.csv`` (rewritten atomically as runs finish) has one row per run: the parameters, the run folder,
its status (finished / failed / interrupted / pending), the reason of a failure (the run's last stderr line or
the task's exception) and the run's summary values. ``OUT/sweep.json`` identifies the sweep (base config and
swept keys) so that running the same sweep into the same OUT resumes it; ``OUT/logs/<name>.log`` holds every
attempt's command, stdout and stderr.

Resuming: a run whose ``summary.json`` says "finished" is skipped; one with a checkpoint is continued with
``lipidflow run --resume``; one with partial outputs and no checkpoint is restarted (``--force``); a failed
run is reported as failed and only rerun (from scratch) with ``retry_failed``.

Workers: a LocalCluster of ``W`` worker processes with ``T`` threads each, every worker running one simulation
at a time (dask resource ``lipidflow_run = 1``) with ``OMP_NUM_THREADS = MKL_NUM_THREADS = NGS_NUM_THREADS = T``; or an existing
cluster (``--scheduler``). There, workers started with ``--resources lipidflow_run=1`` run one simulation at a
time with all their threads; otherwise each worker thread runs one single-threaded simulation. Tasks are
submitted with ``retries=2``; a worker that dies mid-run is replaced by its nanny and the run rescheduled
(its simulation subprocess gets SIGTERM on Linux, so it checkpoints and stops, and the rescheduled task waits
for it before continuing the run). A task that still errors (e.g. ``KilledWorker``) is recorded as failed.

Test hook: the environment variable ``LIPIDFLOW_SWEEP_FAIL_MATCH=TEXT`` (read on the workers) makes every run
whose folder name contains TEXT fail for real: ``--set solver.inverse=sparsecholesky`` is appended to its
command, a Cholesky factorisation of the indefinite saddle-point system, which returns non-finite values at the
first step (exit 3). It exists for the tests only.

Modules: :mod:`.spec` (the sweep file), :mod:`.task` (the worker side), :mod:`.cluster` (LocalCluster or a
scheduler; also used by ``lipidflow figure results --jobs N``), :mod:`.table` (sweep.csv, sweep.json),
:mod:`.runner` (the client side: skip/resume, submit, wait, progress, interrupts).
"""
from __future__ import annotations

from .cluster import connect, fit_cluster, local_client
from .runner import run_sweep, wait_each
from .spec import SweepRun, SweepSpec, load_sweep, run_name, toml_value
from .table import SUMMARY_KEYS
from .task import FAIL_MATCH_ENV, RESOURCE, run_command, run_simulation_task

__all__ = ["SweepSpec", "SweepRun", "load_sweep", "run_name", "toml_value", "run_sweep", "fit_cluster", "run_command",
           "run_simulation_task", "connect", "local_client", "wait_each", "SUMMARY_KEYS", "RESOURCE",
           "FAIL_MATCH_ENV"]
