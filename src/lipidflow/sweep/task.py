"""The task of one sweep run (executed on a dask worker): ``lipidflow run`` as a subprocess, logged."""
from __future__ import annotations

import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

from ..io.rundir import RunDir

__all__ = ["run_simulation_task", "run_command", "task_threads", "one_line", "RESOURCE", "FAIL_MATCH_ENV"]

RESOURCE = "lipidflow_run"          # dask resource: one simulation at a time per slot
FAIL_MATCH_ENV = "LIPIDFLOW_SWEEP_FAIL_MATCH"


def one_line(text, limit: int = 400) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


_PDEATHSIG_SHIM = (
    "import ctypes, os, signal, sys\n"
    "try:\n"
    "    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG\n"
    "except Exception:\n"
    "    pass\n"
    "if os.getppid() != int(sys.argv[1]):\n"
    "    sys.exit(130)\n"
    "os.execv(sys.argv[2], sys.argv[2:])\n"
)


def _with_parent_death_signal(cmd: list[str]) -> list[str]:
    """On Linux, exec ``cmd`` via a shim that asks for SIGTERM when the worker dies (no orphaned runs)."""
    if sys.platform.startswith("linux"):
        return [sys.executable, "-c", _PDEATHSIG_SHIM, str(os.getpid()), *cmd]
    return cmd


def task_threads() -> int:
    """Threads for this task's simulation: a worker's thread count when it runs one simulation at a time."""
    try:
        from distributed import get_worker

        w = get_worker()
        nthreads, slots = w.state.nthreads, w.state.total_resources.get(RESOURCE)
        return max(1, int(nthreads // slots)) if slots else 1
    except Exception:  # noqa: BLE001 - not on a worker, or another dask version
        return 1


def _stop_previous_attempt(pidfile: Path, rundir: str) -> None:
    """Wait for a simulation still running from an earlier attempt of this run (a worker that died).

    Its worker died, so on Linux it already got SIGTERM (parent-death signal) and is checkpointing; a second
    SIGTERM would make it stop without the checkpoint, so it is only sent after 30 s (or at once where there
    is no parent-death signal), and SIGKILL after another 90 s. A simulation whose worker is alive (the same
    run scheduled twice) is waited for.
    """
    try:
        pid, parent = (int(x) for x in pidfile.read_text().split()[:2])
    except (OSError, ValueError):
        return
    import psutil

    try:
        p = psutil.Process(pid)
        if rundir not in p.cmdline():
            return  # the pid was reused
        if p.ppid() == parent and psutil.pid_exists(parent):
            p.wait()
            return
        if not sys.platform.startswith("linux"):
            p.terminate()
        for timeout, then in ((30, p.terminate), (90, p.kill), (30, None)):
            try:
                p.wait(timeout=timeout)
                return
            except psutil.TimeoutExpired:
                if then is not None:
                    then()
    except (psutil.Error, OSError):
        pass


def run_command(base: str, rundir: str, overrides: list[str], fresh: bool = False) -> list[str]:
    """``python -m lipidflow run base --out rundir --quiet --set k=v ...`` plus ``--resume`` when ``rundir``
    holds a checkpoint (and not ``fresh``), else ``--force`` when it holds anything."""
    rd = RunDir(rundir)
    cmd = [sys.executable, "-m", "lipidflow", "run", str(base), "--out", str(rundir), "--quiet"]
    for o in overrides:
        cmd += ["--set", o]
    match = os.environ.get(FAIL_MATCH_ENV)
    if match and match in rd.path.name:  # test hook, see the package docstring
        cmd += ["--set", "solver.inverse=sparsecholesky"]
    if not fresh and rd.has_checkpoint:
        cmd.append("--resume")
    elif not rd.is_empty:
        cmd.append("--force")
    return cmd


def _failure_reason(code: int, err: str) -> str:
    """The last stderr line of a failed run (else the signal or the exit code)."""
    if code == 0:
        return ""
    lines = [ln.strip() for ln in err.splitlines() if ln.strip()]
    if lines:
        return lines[-1]
    if code < 0:
        return f"killed by signal {signal.Signals(-code).name}"
    return f"exit code {code}"


def run_simulation_task(base: str, rundir: str, overrides: list[str], fresh: bool, logdir: str) -> dict:
    """Dask task: run one simulation as a subprocess; returns {code, reason, summary, command}.

    ``fresh`` restarts the run from scratch (``--force``); otherwise a finished run is not rerun, a run with a
    checkpoint is resumed (``--resume``) and partial outputs without a checkpoint are overwritten (``--force``).
    """
    rd, logs = RunDir(rundir), Path(logdir)
    logs.mkdir(parents=True, exist_ok=True)
    pidfile, logfile = logs / f"{rd.path.name}.pid", logs / f"{rd.path.name}.log"
    _stop_previous_attempt(pidfile, rundir)
    summary = rd.summary()
    if not fresh and summary.get("status") == "finished":
        with open(logfile, "a") as log:
            log.write(f"=== attempt {datetime.now().isoformat(timespec='seconds')}: already finished, skipped\n")
        return {"code": 0, "reason": "", "summary": summary, "command": ""}
    cmd = run_command(base, rundir, overrides, fresh)
    threads = str(task_threads())
    env = {**os.environ, "OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads,
           "NGS_NUM_THREADS": threads}  # NGSolve's TaskManager reads NGS_NUM_THREADS, not OMP_NUM_THREADS
    with open(logfile, "a") as log:
        log.write(f"=== attempt {datetime.now().isoformat(timespec='seconds')} on {socket.gethostname()} "
                  f"(worker pid {os.getpid()}, {threads} thread(s)): {shlex.join(cmd)}\n")
        log.flush()
        t0 = time.perf_counter()
        proc = subprocess.Popen(_with_parent_death_signal(cmd), stdout=log, stderr=subprocess.PIPE, env=env,
                                text=True, errors="replace")
        pidfile.write_text(f"{proc.pid} {os.getpid()}\n")
        try:
            _, err = proc.communicate()
        except BaseException:
            proc.terminate()
            raise
        log.write(err)
        log.write(f"=== exit {proc.returncode} after {time.perf_counter() - t0:.1f} s\n")
    pidfile.unlink(missing_ok=True)
    return {"code": proc.returncode, "reason": one_line(_failure_reason(proc.returncode, err)),
            "summary": rd.summary(), "command": shlex.join(cmd)}
