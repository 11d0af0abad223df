"""The loop's writers: energy.csv, timings.csv, the ParaView series, the checkpoint, summary.json, energy.png.

Each is a :class:`~lipidflow.loop.callbacks.Callback` (start / __call__ / finish / checkpoint_meta / restore /
summary_items) that the loop calls when its schedule fires. The loop does not know them: build.py registers them."""
from __future__ import annotations

import math
import time
from pathlib import Path

from ..loop.callbacks import Callback as Writer
from .checkpoint import save_checkpoint
from .csvlog import CSVLog
from .files import write_json
from .plot import plot_energy
from .progress import ProgressBar
from .vtk import VTKSeries

__all__ = ["EnergyWriter", "TimingsWriter", "VTKWriter", "CheckpointWriter", "SummaryWriter",
           "PlotWriter", "Progress", "TIMING_COLUMNS"]

TIMING_COLUMNS = ["step", "t_assembly", "t_analysis", "t_factorization", "t_solve", "t_substeps", "t_step",
                  "t_diagnostics", "krylov_iterations", "factorized"]


class EnergyWriter(Writer):
    """``energy.csv``: ``sim.row`` (columns from ``sim.record.columns``); the step-0 row at the start of a new run."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def start(self, sim) -> None:
        self.log = CSVLog(self.path, sim.record.columns, resume_after=sim.resumed_from)
        if sim.resumed_from is None:
            self.log.write(sim.row)

    def __call__(self, sim) -> None:
        self.log.write(sim.row)

    def finish(self, sim, status: str) -> None:
        self.log.close()


class TimingsWriter(Writer):
    """``timings.csv``: wall times of each step's parts."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def start(self, sim) -> None:
        self.log = CSVLog(self.path, TIMING_COLUMNS, resume_after=sim.resumed_from)

    def __call__(self, sim) -> None:
        self.log.write(sim.timings)

    def finish(self, sim, status: str) -> None:
        self.log.close()


class VTKWriter(Writer):
    """The ParaView series in ``folder`` (frame 0 at the start of a new run)."""

    def __init__(self, folder: Path, subdivision: int = 1):
        self.folder, self.subdivision, self.frames = Path(folder), subdivision, []

    def start(self, sim) -> None:
        self.series = VTKSeries(sim.surface.mesh, sim.state.output_fields(), self.folder, self.subdivision,
                                self.frames)
        if sim.resumed_from is None:
            self.series.write(0.0, 0)

    def __call__(self, sim) -> None:
        self.series.write(sim.clock.t, sim.clock.step)

    def on_remesh(self, sim) -> None:   # the series goes on with the new mesh's frames
        if hasattr(self, "series"):
            self.series.mesh, self.series.fields = sim.surface.mesh, sim.state.output_fields()
            self.series._topology = None

    def checkpoint_meta(self) -> dict:
        return {"vtk_frames": self.series.frames if hasattr(self, "series") else self.frames}

    def restore(self, meta: dict) -> None:
        self.frames = [tuple(f) for f in meta.get("vtk_frames", [])]


class CheckpointWriter(Writer):
    """``checkpoint.npz``: the stepper's state and linear-solver arrays and ``sim.checkpoint_meta()`` plus ``meta``
    (the config);
    also written when a run finishes or is interrupted (never after a failure: the last good one is kept)."""

    def __init__(self, folder: Path, meta: dict | None = None):
        self.folder, self.meta = Path(folder), dict(meta or {})
        self.times: list[float] = []
        self.nbytes = 0

    def __call__(self, sim) -> None:
        t0 = time.perf_counter()
        meta = {**sim.checkpoint_meta(), **self.meta}
        arrays = {**sim.stepper.state_arrays(), **sim.stepper.solver_arrays()}
        _, self.nbytes = save_checkpoint(self.folder, arrays, meta)
        self.times.append(time.perf_counter() - t0)

    def finish(self, sim, status: str) -> None:
        if status in ("finished", "interrupted"):
            self(sim)

    def summary_items(self) -> dict:
        if not self.times:
            return {}
        return {"checkpoint_s_mean": sum(self.times) / len(self.times), "checkpoint_bytes": self.nbytes}


class SummaryWriter(Writer):
    """``summary.json``: status, progress and the latest diagnostics; "running" at the start and when the
    schedule fires, the final status at the finish."""

    def __init__(self, path: Path, meta: dict | None = None):
        self.path, self.meta = Path(path), dict(meta or {})

    def summary(self, sim, status: str) -> dict:
        d, A0 = sim.diagnostics, sim.state.A0
        out = {"status": status, "t": sim.clock.t, "steps": sim.clock.step, "wall_time_s": sim.wall_time(),
               "ndofs": sim.stepper.fes.ndof, "model": sim.model.name, **self.meta,
               "U_H": d["U_H"], "E_total": d["E_total"], "area": d["area"], "volume": d["volume"],
               "reduced_volume": d["reduced_volume"], "volume_target": sim.state.volume_target,
               "volume_drift": d["volume_drift"], "pressure_jump": d["pressure_jump"],
               "area_initial": A0, "area_drift": d["area"] / A0 - 1.0,
               "radius_equivalent": math.sqrt(d["area"] / (4 * math.pi)),
               "min_angle_deg": d["min_angle_deg"], "max_speed": d["max_speed"]}
        if status != "running":
            out.update(sim.summary_items(), dt_final=sim.stepper.dt)
        for name in sim.state.fields:
            out.update({k: d[k] for k in (f"{name}_min", f"{name}_mean", f"{name}_max")})
        return out

    def start(self, sim) -> None:
        write_json(self.path, self.summary(sim, "running"))

    def __call__(self, sim) -> None:
        write_json(self.path, self.summary(sim, "running"))

    def finish(self, sim, status: str) -> None:
        write_json(self.path, self.summary(sim, status))


class PlotWriter(Writer):
    """``energy.png`` from energy.csv when the run ends (whatever its status)."""

    def __init__(self, csv_path: Path, png_path: Path, title: str = ""):
        self.csv_path, self.png_path, self.title = Path(csv_path), Path(png_path), title

    def finish(self, sim, status: str) -> None:
        plot_energy(self.csv_path, self.png_path, title=self.title)


class Progress(Writer):
    """A progress bar on stderr (:class:`~lipidflow.io.progress.ProgressBar`): steps, t, U_H, elapsed and
    remaining time."""

    def start(self, sim) -> None:
        self.bar = ProgressBar("[bold]lipidflow", sim.estimate_steps(), completed=sim.clock.step, eta=True,
                               text="t={task.fields[t]:.4g}  U_H={task.fields[U]:.5g}", t=sim.clock.t,
                               U=sim.diagnostics.get("U_H", float("nan"))).start()

    def __call__(self, sim) -> None:
        self.bar.update(advance=1, t=sim.clock.t, U=sim.diagnostics["U_H"])

    def finish(self, sim, status: str) -> None:
        self.bar.stop()
