"""The public API for scripts and notebooks (the CLI is a thin client of it).

    import lipidflow
    cfg = lipidflow.load_config("case.toml", overrides={"time.t_end": 1.0})
    run = lipidflow.run(cfg, out="runs/x")           # a finished Run (raises RunFailed / KeyboardInterrupt)
    run = lipidflow.open_run("runs/x")
    run.energy        # pandas DataFrame of energy.csv
    run.summary       # dict of summary.json
    run.config        # the RunConfig it ran with

Step-level control: ``sim = lipidflow.build_simulation(cfg)`` (or ``lipidflow.Simulation(model, surface,
stepper, t_end=…)``), ``sim.add_callback(fn, lipidflow.IterationInterval(10))``, ``sim.step()``, ``sim.run()``.
"""
from __future__ import annotations

import math
import os
from functools import cached_property
from pathlib import Path

from .build import build_model, build_simulation
from .config import ConfigError, RunConfig, dump_config, parse_config
from .io.files import atomic_write_text
from .io.rundir import RunDir, RunDirError

__all__ = ["run", "open_run", "Run", "prepare_run", "check_config", "estimate_size", "machine_memory"]


class Run:
    """A run folder, read lazily: ``energy``, ``timings`` (pandas DataFrames), ``summary``, ``config``.

    Nothing is read when the object is made. ``summary``, ``status``, ``energy`` and ``timings`` read their file
    on every access (so they follow a run that is still going); ``config`` is read once and cached. The run may
    be finished or not.

    Parameters
    ----------
    path : str or os.PathLike
        The run folder.

    Attributes
    ----------
    dir : lipidflow.io.rundir.RunDir
        The folder, with its readers (``RunDir(path)``).

    Raises
    ------
    FileNotFoundError
        If ``path`` is not an existing folder.

    See Also
    --------
    open_run : The same, as a function.

    Examples
    --------
    >>> import lipidflow
    >>> run = lipidflow.open_run("runs/x")
    >>> run.status
    'finished'
    >>> U_H = run.energy["U_H"]      # a pandas Series, one value per logged step
    """

    def __init__(self, path):
        self.dir = RunDir(path)
        if not self.dir.path.is_dir():
            raise FileNotFoundError(f"run folder '{self.dir.path}' does not exist")

    @property
    def path(self) -> Path:
        """The run folder (a :class:`pathlib.Path`)."""
        return self.dir.path

    def __repr__(self):
        return f"Run({str(self.path)!r}, status={self.status!r})"

    @property
    def summary(self) -> dict:
        """The dict of summary.json, read on every access ({} if it is missing or unreadable)."""
        return self.dir.summary()

    @property
    def status(self) -> str | None:
        """The status in summary.json: "running", "finished", "failed" or "interrupted" (None without one)."""
        return self.dir.status

    @cached_property
    def config(self) -> RunConfig:
        """The :class:`~lipidflow.config.RunConfig` of config.toml, read and validated at the first access."""
        return parse_config(self.dir.config_dict(), str(self.dir / "config.toml"))

    @property
    def energy(self):
        """The pandas DataFrame of energy.csv (one row per logged step), read on every access."""
        import pandas as pd

        return pd.read_csv(self.dir / "energy.csv")

    @property
    def timings(self):
        """The pandas DataFrame of timings.csv (the time spent in each step), read on every access."""
        import pandas as pd

        return pd.read_csv(self.dir / "timings.csv")


#: the size estimate (measured): DOFs ≈ 33·4π(R/maxh)² without extra fields (32.1–32.9 for maxh 0.3–0.08; R the
#: radius or the largest semi-axis), +15 % per extra scalar field (β), ≈ 12.5 kB per DOF at the peak (at 200k DOFs,
#: docs/numerics.md §16)
DOFS_PER_H2 = 33.0 * 4 * math.pi
DOFS_PER_FIELD = 0.15
BYTES_PER_DOF = 12.5e3
#: the share of the machine's memory a run may plan to use
MEMORY_SHARE = 0.8


def machine_memory() -> float:
    """Physical memory of this machine in bytes (inf if unknown)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def estimate_size(cfg: RunConfig) -> tuple[float, float]:
    """(DOFs, peak bytes) of a sphere or ellipsoid run (the constants above; not for a mesh file)."""
    R = max(cfg.surface.semi_axes())
    ndof = DOFS_PER_H2 * (R / cfg.surface.maxh) ** 2 * (1 + DOFS_PER_FIELD * len(build_model(cfg).fields()))
    return ndof, ndof * BYTES_PER_DOF


def check_config(cfg: RunConfig) -> list[str]:
    """Check a config against this machine and its files: what ``lipidflow check`` checks beyond the schema.

    The schema (:func:`~lipidflow.config.parse_config`) accepts or refuses a config whatever machine reads it; this
    checks that the run fits here. For a sphere or an ellipsoid, the estimated peak memory of ``surface.maxh``
    (:func:`estimate_size`) must be at most 80 % of the machine's; a ``surface.shape = "file"`` mesh must be
    readable as a closed, manifold, orientable triangulation. :func:`prepare_run` (so :func:`run` and
    ``lipidflow run``) calls it before anything is written.

    Parameters
    ----------
    cfg : RunConfig
        A validated configuration (:func:`~lipidflow.config.load_config`).

    Returns
    -------
    list of str
        What was found, one line each: for a sphere or an ellipsoid the estimate, e.g. ``"surface.maxh = 0.3:
        about 4.3e+03 DOFs, needing about 0.05 GB; this machine has 7.75 GB"``.

    Raises
    ------
    ConfigError
        One line: that estimate with "(use a larger maxh)" when it exceeds 80 % of the machine's memory, or,
        starting with ``surface.path:`` and naming the file, a mesh file that cannot be read or is not such a
        triangulation.
    """
    if cfg.surface.shape == "file":
        from .geometry.meshfile import SurfaceFileError, read_triangulation

        try:
            _, tris = read_triangulation(cfg.surface.path)
        except SurfaceFileError as exc:
            raise ConfigError(f"surface.path: {exc}") from None
        return [f"surface.path: {len(tris)} triangles, closed, manifold and orientable"]
    ndof, need = estimate_size(cfg)
    have = machine_memory()
    line = (f"surface.maxh = {cfg.surface.maxh:g}: about {ndof:.2g} DOFs, needing about {need / 2**30:.3g} GB; "
            f"this machine has {have / 2**30:.3g} GB")
    if need > MEMORY_SHARE * have:
        raise ConfigError(f"{line} (use a larger maxh)")
    return [line]


def open_run(path) -> Run:
    """Open the run in folder ``path`` (finished or not).

    Parameters
    ----------
    path : str or os.PathLike
        The run folder.

    Returns
    -------
    Run
        The run, read lazily.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not an existing folder.

    Examples
    --------
    >>> import lipidflow
    >>> run = lipidflow.open_run("runs/x")
    >>> run.summary["status"]
    'finished'
    """
    return Run(path)


def prepare_run(cfg: RunConfig, out, *, force: bool = False, resume: bool = False, progress: bool = False,
                callbacks=()):
    """Check the folder, build the Simulation, prepare the folder and write the resolved config.

    The order is: :func:`check_config` (the machine's memory, the mesh file); check that ``out`` may be written
    (empty, ``force`` or ``resume``); build the
    :class:`~lipidflow.loop.simulation.Simulation` of ``cfg`` with the writers into ``out``
    (:func:`~lipidflow.build.build_simulation`; nothing written yet); then, for a new run, empty (``force``) or
    create the folder, and write the resolved config.toml (:func:`~lipidflow.config.dump_config`; for
    ``resume`` it replaces the folder's). What :func:`run` and ``lipidflow run`` use; call ``sim.run()`` next.

    Parameters
    ----------
    cfg : RunConfig
        The validated configuration.
    out : str or os.PathLike
        The run folder (created if missing).
    force : bool, default False
        Accept a non-empty folder: its content is deleted.
    resume : bool, default False
        Continue from the checkpoint in ``out``, which must have been written by the same config.
    progress : bool, default False
        Add a progress bar on stderr.
    callbacks : iterable of (callback, schedule) pairs, default ()
        Extra callbacks, registered as by :func:`~lipidflow.build.build_simulation`.

    Returns
    -------
    Simulation
        The initialised (or restored) simulation, not yet run.

    Raises
    ------
    ConfigError
        For bad input, with nothing written: :func:`check_config` refuses the config (too fine a ``surface.maxh``
        for this machine, an unusable mesh file), the folder cannot be used (exists and is not a folder, is not
        empty without ``force``, has no checkpoint for ``resume``, ``force`` together with ``resume``), its
        checkpoint is unreadable or was written by another config, the mesh file is unreadable, or
        ``[constraints]`` asks for a deflation that the initial surface cannot do.
    """
    check_config(cfg)
    rundir = RunDir(out)
    try:
        rundir.check_writable(force=force, resume=resume)
    except RunDirError as exc:
        raise ConfigError(str(exc)) from None
    sim = build_simulation(cfg, rundir.path, resume=resume, progress=progress, callbacks=callbacks)
    if not resume:
        rundir.prepare(force=True)
    atomic_write_text(rundir / "config.toml", dump_config(cfg))
    return sim


def run(cfg: RunConfig, out, *, force: bool = False, resume: bool = False, progress: bool = False,
        callbacks=()) -> Run:
    """Run ``cfg`` into the folder ``out`` and return the finished run.

    The folder's files are described in docs/getting-started.md, the columns of energy.csv in docs/models.md.
    This is :func:`prepare_run` followed by ``Simulation.run()``.

    Parameters
    ----------
    cfg : RunConfig
        The validated configuration (:func:`~lipidflow.config.load_config`,
        :func:`~lipidflow.config.parse_config`).
    out : str or os.PathLike
        The run folder: absent or empty for a new run (created if missing).
    force : bool, default False
        Overwrite a non-empty folder (its content is deleted first).
    resume : bool, default False
        Continue from the folder's checkpoint (written by the same config). Not with ``force``.
    progress : bool, default False
        Show a progress bar on stderr.
    callbacks : iterable of (callback, schedule) pairs, default ()
        Extra callbacks: each a :class:`~lipidflow.loop.callbacks.Callback` or a function ``fn(sim)``, with its
        schedule (None: every step); registered as by :func:`~lipidflow.build.build_simulation`.

    Returns
    -------
    Run
        The finished run in ``out``.

    Raises
    ------
    ConfigError
        Bad input; nothing written (see :func:`prepare_run`).
    RunFailed
        A numerical failure: the outputs and the last good checkpoint are kept, status "failed".
    KeyboardInterrupt
        SIGINT/SIGTERM or ``sim.request_stop``: checkpointed, status "interrupted" (continue with
        ``resume=True``).

    Examples
    --------
    >>> import lipidflow
    >>> cfg = lipidflow.load_config("examples/nsh_sym_demo.toml", overrides={"time.t_end": 1.0})
    >>> run = lipidflow.run(cfg, out="runs/x")
    >>> run.status
    'finished'
    """
    prepare_run(cfg, out, force=force, resume=resume, progress=progress, callbacks=callbacks).run()
    return Run(out)
