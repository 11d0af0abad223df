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
at a time (dask resource ``lipidflow_run = 1``) with ``OMP_NUM_THREADS = MKL_NUM_THREADS = T``; or an existing
cluster (``--scheduler``). There, workers started with ``--resources lipidflow_run=1`` run one simulation at a
time with all their threads; otherwise each worker thread runs one single-threaded simulation. Tasks are
submitted with ``retries=2``; a worker that dies mid-run is replaced by its nanny and the run rescheduled
(its simulation subprocess gets SIGTERM on Linux, so it checkpoints and stops, and the rescheduled task waits
for it before continuing the run). A task that still errors (e.g. ``KilledWorker``) is recorded as failed.

Test hook: the environment variable ``LIPIDFLOW_SWEEP_FAIL_MATCH=TEXT`` (read on the workers) makes every run
whose folder name contains TEXT fail for real: ``--set solver.inverse=sparsecholesky`` is appended to its
command, a Cholesky factorisation of the indefinite saddle-point system, which returns non-finite values at the
first step (exit 3). It exists for the tests only.
"""
from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Callable

from .config import ConfigError, apply_overrides, load_config, read_toml
from .io.files import atomic_write_text

__all__ = ["SweepSpec", "SweepRun", "load_sweep", "run_name", "toml_value", "run_sweep", "fit_cluster", "run_command",
           "SUMMARY_KEYS", "RESOURCE", "FAIL_MATCH_ENV"]

SUMMARY_KEYS = ("t", "steps", "wall_time_s", "ndofs", "U_H", "E_total", "area", "volume", "radius_equivalent",
                "beta_mean")
RESOURCE = "lipidflow_run"
FAIL_MATCH_ENV = "LIPIDFLOW_SWEEP_FAIL_MATCH"
CSV_NAME, MANIFEST_NAME, LOG_DIR = "sweep.csv", "sweep.json", "logs"
EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 2, 3, 130
TASK_RETRIES = 2


# ----------------------------------------------------------------------------------------------------------
# the sweep file
@dataclass(frozen=True)
class SweepRun:
    """One combination: its folder name, parameter values (sweep-file order) and ``--set`` overrides."""

    name: str
    params: dict
    overrides: tuple[str, ...]


@dataclass
class SweepSpec:
    path: Path
    base: Path                      # absolute
    keys: list[str]                 # sweep-file order
    values: dict[str, list]
    runs: list[SweepRun]
    base_config: dict = field(repr=False)  # the resolved base config (JSON-normalised), identifies the sweep

    def manifest(self) -> dict:
        return {"sweep_file": str(self.path.resolve()), "base": str(self.base), "keys": self.keys,
                "values": self.values, "runs": [r.name for r in self.runs], "base_config": self.base_config}


def toml_value(v: Any) -> str:
    """``v`` as an inline TOML value (the text ``--set key=TEXT`` parses back to ``v``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        items = [f"{k if re.fullmatch(r'[A-Za-z0-9_-]+', k) else json.dumps(k)} = {toml_value(x)}"
                 for k, x in v.items()]
        return "{ " + ", ".join(items) + " }" if items else "{}"
    raise TypeError(f"unsupported value type {type(v).__name__} ({v!r})")


def _name_text(v: Any) -> str:
    return v if isinstance(v, str) else toml_value(v).replace(" ", "")


_UNSAFE = re.compile(r"[^A-Za-z0-9._=+-]+")


def run_name(params: dict) -> str:
    """Stable folder name of a combination: ``key=value`` sorted by key, joined by ``__``.

    Characters other than letters, digits and ``._=+-`` become ``_``; a name that changed that way or is longer
    than 120 characters gets the first 8 hex digits of the SHA-1 of the exact text appended (still stable).
    """
    raw = "__".join(f"{k}={_name_text(params[k])}" for k in sorted(params))
    safe = _UNSAFE.sub("_", raw).strip("_") or "run"
    if safe != raw or len(safe) > 120:
        safe = f"{safe[:100]}__{hashlib.sha1(raw.encode()).hexdigest()[:8]}"
    return safe


def _flatten(table: dict, prefix: str = "") -> list[tuple[str, Any]]:
    items = []
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):  # unquoted dotted keys (model.kappa = [...]) arrive as nested tables
            items += _flatten(v, key)
        else:
            items.append((key, v))
    return items


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file; every combination's config is validated (raise ConfigError, one line)."""
    path = Path(path)
    src = f"sweep '{path}'"
    data = read_toml(path, "sweep file")
    for k in data:
        if k not in ("base", "sweep"):
            raise ConfigError(f"{src}: unknown key '{k}' (expected base = \"case.toml\" and a [sweep] table)")
    if "base" not in data:
        raise ConfigError(f"{src}: missing required key 'base' (the base config, relative to the sweep file)")
    if not isinstance(data["base"], str) or not data["base"]:
        raise ConfigError(f"{src}: base: must be a file name (got {data['base']!r})")
    base = Path(data["base"]).expanduser()
    base = (base if base.is_absolute() else path.parent / base).resolve()
    if not base.is_file():
        raise ConfigError(f"{src}: base: config file '{base}' does not exist")
    try:
        base_cfg = load_config(base)
    except ConfigError as exc:
        raise ConfigError(f"{src}: base: {exc}") from None
    raw_base = read_toml(base, "config file")
    table = data.get("sweep")
    if table is None:
        raise ConfigError(f"{src}: missing required table [sweep] (lists under quoted dotted keys, "
                          "e.g. \"model.kappa\" = [0.1, 0.2])")
    if not isinstance(table, dict):
        raise ConfigError(f"{src}: sweep: must be a table of lists (got {table!r})")
    items = _flatten(table)
    if not items:
        raise ConfigError(f"{src}: [sweep] is empty (give lists under quoted dotted keys, "
                          "e.g. \"model.kappa\" = [0.1, 0.2])")
    keys, values, texts = [], {}, {}
    for key, vals in items:
        if key in values:
            raise ConfigError(f"{src}: [sweep] '{key}': given twice")
        if not isinstance(vals, list):
            raise ConfigError(f"{src}: [sweep] '{key}': must be a list of values (got {vals!r})")
        if not vals:
            raise ConfigError(f"{src}: [sweep] '{key}': empty list (give at least one value)")
        try:
            tx = [toml_value(v) for v in vals]
        except TypeError as exc:
            raise ConfigError(f"{src}: [sweep] '{key}': {exc}") from None
        dup = next((t for t in tx if tx.count(t) > 1), None)
        if dup is not None:
            raise ConfigError(f"{src}: [sweep] '{key}': value {dup} given twice")
        keys.append(key)
        values[key], texts[key] = vals, tx
    # model.name first: which model.* keys exist depends on it (as for --set)
    order = sorted(keys, key=lambda k: k != "model.name")
    for key in keys:  # key errors first, with the messages of --set
        pre = [f"model.name={texts['model.name'][0]}"] if "model.name" in values and key != "model.name" else []
        try:
            apply_overrides(raw_base, [*pre, f"{key}={texts[key][0]}"], str(base))
        except ConfigError as exc:
            raise ConfigError(f"{src}: [sweep] {exc}") from None
    runs, seen, meshes = [], {}, set()
    for combo in itertools.product(*(range(len(values[k])) for k in keys)):
        idx = dict(zip(keys, combo))
        params = {k: values[k][idx[k]] for k in keys}
        name = run_name(params)
        overrides = tuple(f"{k}={texts[k][idx[k]]}" for k in order)
        if name in seen:
            raise ConfigError(f"{src}: [sweep] runs {seen[name]} and {overrides} get the same folder name '{name}'")
        seen[name] = overrides
        try:
            cfg = load_config(base, list(overrides))
        except ConfigError as exc:
            raise ConfigError(f"{src}: run '{name}': {exc}") from None
        if cfg.surface.shape == "file" and cfg.surface.path not in meshes:
            from .geometry.meshfile import SurfaceFileError, read_triangulation

            try:
                read_triangulation(cfg.surface.path)
            except SurfaceFileError as exc:
                raise ConfigError(f"{src}: run '{name}': surface.path: {exc}") from None
            meshes.add(cfg.surface.path)
        runs.append(SweepRun(name, params, overrides))
    return SweepSpec(path, base, keys, values, runs, _normalise(base_cfg.model_dump(exclude={"meta"})))


def _normalise(d: dict) -> dict:
    return json.loads(json.dumps(d, sort_keys=True))


# ----------------------------------------------------------------------------------------------------------
# files
def _read_summary(rundir: Path) -> dict:
    try:
        s = json.loads((Path(rundir) / "summary.json").read_text())
        return s if isinstance(s, dict) else {}
    except (OSError, ValueError):
        return {}


def _has_checkpoint(rundir: Path) -> bool:
    try:
        from .io.checkpoint import CHECKPOINT
    except ImportError:  # pragma: no cover - older trees without checkpoints
        CHECKPOINT = "checkpoint.npz"
    rundir = Path(rundir)
    return (rundir / CHECKPOINT).is_file() or ((rundir / "checkpoint").is_dir()
                                              and any((rundir / "checkpoint").iterdir()))


def _one_line(text: str, limit: int = 400) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ----------------------------------------------------------------------------------------------------------
# the task (runs on a worker)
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


def _task_threads() -> int:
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
    rd = Path(rundir)
    cmd = [sys.executable, "-m", "lipidflow", "run", str(base), "--out", str(rundir), "--quiet"]
    for o in overrides:
        cmd += ["--set", o]
    match = os.environ.get(FAIL_MATCH_ENV)
    if match and match in rd.name:  # test hook, see the module docstring
        cmd += ["--set", "solver.inverse=sparsecholesky"]
    if not fresh and _has_checkpoint(rd):
        cmd.append("--resume")
    elif rd.exists() and any(rd.iterdir()):
        cmd.append("--force")
    return cmd


def run_simulation_task(base: str, rundir: str, overrides: list[str], fresh: bool, logdir: str) -> dict:
    """Dask task: run one simulation as a subprocess; returns {code, reason, summary, command}.

    ``fresh`` restarts the run from scratch (``--force``); otherwise a finished run is not rerun, a run with a
    checkpoint is resumed (``--resume``) and partial outputs without a checkpoint are overwritten (``--force``).
    """
    rd, logs = Path(rundir), Path(logdir)
    logs.mkdir(parents=True, exist_ok=True)
    pidfile, logfile = logs / f"{rd.name}.pid", logs / f"{rd.name}.log"
    _stop_previous_attempt(pidfile, rundir)
    summary = _read_summary(rd)
    if not fresh and summary.get("status") == "finished":
        with open(logfile, "a") as log:
            log.write(f"=== attempt {datetime.now().isoformat(timespec='seconds')}: already finished, skipped\n")
        return {"code": 0, "reason": "", "summary": summary, "command": ""}
    cmd = run_command(base, rundir, overrides, fresh)
    threads = str(_task_threads())
    env = {**os.environ, "OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads}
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
    code = proc.returncode
    reason = ""
    if code != 0:
        lines = [ln.strip() for ln in err.splitlines() if ln.strip()]
        if lines:
            reason = lines[-1]
        elif code < 0:
            reason = f"killed by signal {signal.Signals(-code).name}"
        else:
            reason = f"exit code {code}"
    return {"code": code, "reason": _one_line(reason), "summary": _read_summary(rd), "command": shlex.join(cmd)}


# ----------------------------------------------------------------------------------------------------------
# the sweep (runs on the client)
def _cpu_count() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def fit_cluster(workers: int | None, n_runs: int, cpus: int | None = None) -> tuple[int, int]:
    """(worker processes, threads per worker) of the default LocalCluster.

    Without ``workers``: 1 thread per simulation up to 4 cores, else 2, and as many workers as that fills.
    Never more workers than runs.
    """
    cpus = cpus or _cpu_count()
    if workers:
        threads = max(1, cpus // workers)
    else:
        threads = 1 if cpus <= 4 else 2
        workers = max(1, cpus // threads)
    return max(1, min(workers, n_runs)), threads


def check_output(out: Path, spec: SweepSpec, force: bool) -> bool:
    """Whether ``out`` holds a previous run of this sweep (resume); raise ConfigError if it may not be used."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output '{out}' exists and is not a directory")
    if not out.exists() or not any(out.iterdir()):
        return False
    if force:
        o = out.resolve()
        for f in (spec.path.resolve(), spec.base):
            if f.is_relative_to(o):
                raise ConfigError(f"--force would delete '{out}', which contains '{f}'; choose another --out")
        return False
    try:
        manifest = json.loads((out / MANIFEST_NAME).read_text())
        same = ((out / CSV_NAME).is_file() and set(manifest["keys"]) == set(spec.keys)
                and _normalise(manifest["base_config"]) == spec.base_config)
    except (OSError, ValueError, KeyError, TypeError):
        same = False
    if not same:
        what = ("holds a sweep with another base config or other swept keys" if (out / CSV_NAME).is_file()
                else "exists and is not empty and holds no sweep.csv of this sweep")
        raise ConfigError(f"output directory '{out}' {what} (use --force to overwrite, or another --out)")
    return True


def _previous_rows(out: Path) -> dict[str, dict]:
    try:
        with open(out / CSV_NAME, newline="") as fh:
            return {r["run_dir"]: r for r in csv.DictReader(fh)}
    except (OSError, KeyError, csv.Error):
        return {}


class _Table:
    """The rows of sweep.csv, rewritten atomically on every change."""

    def __init__(self, out: Path, spec: SweepSpec):
        self.out, self.spec = out, spec
        self.rows: dict[str, dict] = {}
        for r in spec.runs:
            self.rows[r.name] = {**{k: _csv_value(v) for k, v in r.params.items()}, "run_dir": r.name,
                                 "status": "pending", "reason": ""}

    def set(self, name: str, status: str, reason: str = "", summary: dict | None = None) -> None:
        row = self.rows[name]
        row["status"], row["reason"] = status, _one_line(reason) if reason else ""
        for k in SUMMARY_KEYS:
            row[k] = (summary or {}).get(k, "")
            if row[k] is None:
                row[k] = ""

    def count(self, status: str) -> int:
        return sum(r["status"] == status for r in self.rows.values())

    def write(self) -> None:
        keys = [k for k in SUMMARY_KEYS if k != "beta_mean" or any(r.get(k) != "" for r in self.rows.values()
                                                                   if k in r)]
        cols = [*self.spec.keys, "run_dir", "status", "reason", *keys]
        buf = io.StringIO()
        w = csv.DictWriter(buf, cols, extrasaction="ignore", restval="", lineterminator="\n")
        w.writeheader()
        for r in self.spec.runs:
            w.writerow(self.rows[r.name])
        atomic_write_text(self.out / CSV_NAME, buf.getvalue())


def _csv_value(v: Any) -> str:
    return v if isinstance(v, str) else toml_value(v)


def _connect(scheduler: str | None, workers: int | None, n_runs: int):
    """(client, cluster or None, use the RESOURCE restriction, description)."""
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("lipidflow sweep needs dask.distributed: pip install 'lipidflow[sweep]'") from None
    if scheduler:
        try:
            client = Client(scheduler, timeout="15s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"--scheduler '{scheduler}': cannot connect ({_one_line(exc, 200)})") from None
        ws = _workers(client)
        use_res = any(RESOURCE in (w.get("resources") or {}) for w in ws)
        desc = f"scheduler {scheduler} ({len(ws)} worker(s){', ' + RESOURCE + ' resource' if use_res else ''})"
        return client, None, use_res, desc
    n, threads = fit_cluster(workers, n_runs)
    cluster = LocalCluster(n_workers=n, threads_per_worker=threads, processes=True, resources={RESOURCE: 1},
                           dashboard_address=None, silence_logs=logging.CRITICAL)  # runs log to OUT/logs
    client = Client(cluster)
    return client, cluster, True, f"LocalCluster {n} worker(s) x {threads} thread(s)"


def run_sweep(spec: SweepSpec, out: Path, *, workers: int | None = None, scheduler: str | None = None,
              force: bool = False, retry_failed: bool = False, progress: bool | None = None,
              echo: Callable[[str], None] | None = None) -> int:
    """Run (or resume) the sweep into ``out``; returns the exit code (0 all finished, 3 any failed, 130
    interrupted). Raises ConfigError (nothing written) for an unusable ``out`` or scheduler."""
    out = Path(out)
    echo = echo or (lambda s: print(s, file=sys.stderr, flush=True))
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers: must be >= 1 (got {workers})")
    resume = check_output(out, spec, force)
    table = _Table(out, spec)
    todo: list[tuple[SweepRun, bool]] = []  # (run, fresh)
    prev = _previous_rows(out) if resume else {}
    for r in spec.runs:
        rd = out / r.name
        s = _read_summary(rd) if resume else {}
        old = prev.get(r.name, {})
        if s.get("status") == "finished":
            table.set(r.name, "finished", summary=s)
        elif s.get("status") == "failed" or old.get("status") == "failed":
            if retry_failed:
                todo.append((r, s.get("status") == "failed"))
            else:
                table.set(r.name, "failed", old.get("reason") or s.get("message") or "failed", summary=s)
        else:
            if s:
                table.set(r.name, "pending", summary=s)
            todo.append((r, False))
    client = cluster = None
    if todo:
        try:
            client, cluster, use_res, desc = _connect(scheduler, workers, len(todo))
        except KeyboardInterrupt:  # while the cluster starts: nothing written yet
            echo("sweep interrupted before any run started")
            return EXIT_INTERRUPTED
    try:
        if force and out.exists():
            shutil.rmtree(out)
        (out / LOG_DIR).mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / MANIFEST_NAME, json.dumps(spec.manifest(), indent=2) + "\n")
        table.write()
        n_skip = len(spec.runs) - len(todo)
        echo(f"sweep {spec.path}: {len(spec.runs)} run(s) -> {out}"
             + (f"; {table.count('finished')} finished and {table.count('failed')} failed before" if n_skip else "")
             + (f"; {len(todo)} to run on {desc}" if todo else ""))
        if not todo:
            return _exit_code(table)
        return _execute(client, spec, out, table, todo, use_res, progress, echo)
    finally:
        for c in (client, cluster):
            if c is not None:
                try:
                    c.close()
                except Exception:  # noqa: BLE001 - shutting down
                    pass


def _exit_code(table: _Table) -> int:
    if table.count("interrupted") or table.count("pending"):
        return EXIT_INTERRUPTED
    return EXIT_FAILED if table.count("failed") else EXIT_OK


def _execute(client, spec: SweepSpec, out: Path, table: _Table, todo, use_res: bool, progress, echo) -> int:
    kw = {"resources": {RESOURCE: 1}} if use_res else {}
    futures = {}
    for r, fresh in todo:
        f = client.submit(run_simulation_task, str(spec.base), str((out / r.name).resolve()), list(r.overrides),
                          fresh, str((out / LOG_DIR).resolve()), retries=TASK_RETRIES, pure=False, **kw)
        futures[f] = r
    show = _Progress(len(spec.runs), len(spec.runs) - len(todo), table.count("failed"),
                     sys.stderr.isatty() if progress is None else progress, echo)
    old_term = None
    try:
        old_term = signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread
        pass
    pending = dict(futures)
    try:
        with show:
            while pending:
                done = [f for f in pending if f.done() or f.status == "lost"]
                for f in done:
                    r = pending.pop(f)
                    status, reason, summary = _outcome(f)
                    table.set(r.name, status, reason, summary)
                    table.write()
                    show.finished(r.name, status, reason)
                if pending and not done:
                    show.running(_count_running(client, pending, use_res))
                    time.sleep(0.5)
    except KeyboardInterrupt:
        for r in pending.values():
            if (out / r.name).exists():  # started (its simulation gets SIGTERM and checkpoints)
                table.set(r.name, "interrupted", "sweep interrupted", _read_summary(out / r.name))
        table.write()
        for f in pending:
            f.cancel()
        echo(f"sweep interrupted: {table.count('finished')} finished, {table.count('failed')} failed, "
             f"{table.count('interrupted')} interrupted, {table.count('pending')} pending; "
             "run the same command again to resume")
        return EXIT_INTERRUPTED
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    return _exit_code(table)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _outcome(f) -> tuple[str, str, dict]:
    if f.status == "lost":
        return "failed", "the task's result was lost (scheduler connection?)", {}
    try:
        res = f.result()
    except BaseException as exc:  # noqa: BLE001 - KilledWorker, a task exception, a cancelled future
        if isinstance(exc, KeyboardInterrupt):
            raise
        return "failed", f"{type(exc).__name__}: {exc}", {}
    code, summary = res["code"], res.get("summary") or {}
    if code == 0 and summary.get("status") == "finished":
        return "finished", "", summary
    if code == 0:
        return "failed", f"exit 0 but summary.json status is {summary.get('status')!r}", summary
    if code == EXIT_INTERRUPTED:
        return "interrupted", res["reason"], summary
    return "failed", res["reason"], summary


def _workers(client) -> list[dict]:
    try:
        info = client.scheduler_info(n_workers=-1)
    except TypeError:  # older distributed: all workers anyway
        info = client.scheduler_info()
    return list(info.get("workers", {}).values())


def _count_running(client, pending, use_res: bool) -> int:
    """Runs being executed: our tasks processing on a worker, at most the workers' simulation slots."""
    try:
        keys = {k for ks in client.processing().values() for k in ks}
        workers = _workers(client)
    except Exception:  # noqa: BLE001 - scheduler unreachable, another dask version
        return 0
    slots = sum(int((w.get("resources") or {}).get(RESOURCE, 0)) if use_res else int(w.get("nthreads", 1))
                for w in workers)
    return min(sum(f.key in keys for f in pending), slots)


class _Progress:
    """runs done / running / failed: a rich progress bar on a terminal, else one line per finished run."""

    def __init__(self, total: int, done: int, failed: int, live: bool, echo):
        self.total, self.done, self.failed, self.n_running, self.live, self.echo = total, done, failed, 0, live, echo
        self.bar = None

    def __enter__(self):
        if self.live:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                                TextColumn("done, {task.fields[running]} running, {task.fields[failed]} failed"),
                                TimeElapsedColumn(), console=Console(stderr=True), transient=False,
                                refresh_per_second=2)
            self.bar.__enter__()
            self.task = self.bar.add_task("sweep", total=self.total, completed=self.done, running=0,
                                          failed=self.failed)
        return self

    def running(self, n: int) -> None:
        self.n_running = n
        if self.bar:
            self.bar.update(self.task, running=n)

    def finished(self, name: str, status: str, reason: str) -> None:
        self.done += 1
        self.failed += status == "failed"
        msg = f"[{self.done}/{self.total}] {name}: {status}" + (f": {reason}" if reason else "")
        self.n_running = max(0, self.n_running - 1)
        if self.bar:
            self.bar.update(self.task, completed=self.done, failed=self.failed, running=self.n_running)
            self.bar.console.print(msg, highlight=False, markup=False)
        else:
            self.echo(msg)

    def __exit__(self, *exc):
        if self.bar:
            self.bar.__exit__(*exc)
