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

from functools import cached_property
from pathlib import Path

from .build import build_simulation
from .config import ConfigError, RunConfig, dump_config, parse_config
from .io.files import atomic_write_text
from .io.rundir import RunDir, RunDirError

__all__ = ["run", "open_run", "Run", "prepare_run", "check_config"]


class Run:
    """A run folder, read lazily: ``energy``, ``timings`` (pandas DataFrames), ``summary``, ``config``."""

    def __init__(self, path):
        self.dir = RunDir(path)
        if not self.dir.path.is_dir():
            raise FileNotFoundError(f"run folder '{self.dir.path}' does not exist")

    @property
    def path(self) -> Path:
        return self.dir.path

    def __repr__(self):
        return f"Run({str(self.path)!r}, status={self.status!r})"

    @property
    def summary(self) -> dict:
        return self.dir.summary()

    @property
    def status(self) -> str | None:
        return self.dir.status

    @cached_property
    def config(self) -> RunConfig:
        return parse_config(self.dir.config_dict(), str(self.dir / "config.toml"))

    @property
    def energy(self):
        import pandas as pd

        return pd.read_csv(self.dir / "energy.csv")

    @property
    def timings(self):
        import pandas as pd

        return pd.read_csv(self.dir / "timings.csv")


def check_config(cfg: RunConfig) -> None:
    """What ``lipidflow check`` checks beyond the schema: a ``surface.shape = "file"`` mesh must be readable as a
    closed, manifold, orientable triangulation (ConfigError naming the file otherwise)."""
    if cfg.surface.shape != "file":
        return
    from .geometry.meshfile import SurfaceFileError, read_triangulation

    try:
        read_triangulation(cfg.surface.path)
    except SurfaceFileError as exc:
        raise ConfigError(f"surface.path: {exc}") from None


def open_run(path) -> Run:
    """The run in folder ``path`` (finished or not)."""
    return Run(path)


def prepare_run(cfg: RunConfig, out, *, force: bool = False, resume: bool = False, progress: bool = False,
                callbacks=()):
    """Check the folder, build the Simulation (nothing written yet), then empty the folder (``force``) and write
    the resolved config. Returns the Simulation; raises ConfigError (nothing written) for bad input."""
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
    """Run ``cfg`` into the folder ``out`` (its files: docs/getting-started.md; energy.csv's columns:
    docs/models.md); ``resume`` continues from its checkpoint, ``force`` overwrites a non-empty folder.
    ``callbacks``: extra (callback, schedule) pairs.

    Returns the finished :class:`Run`. Raises ConfigError (bad input, nothing written), RunFailed (outputs and
    the last good checkpoint kept, status "failed") or KeyboardInterrupt (checkpointed, status "interrupted").
    """
    prepare_run(cfg, out, force=force, resume=resume, progress=progress, callbacks=callbacks).run()
    return Run(out)
