"""The run loop: config → surface, model, stepper → steps with diagnostics, CSV, ParaView, plot, summary."""
from __future__ import annotations

import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import ngsolve as ngs

from . import __version__
from .config import ConfigError, RunConfig, dump_config
from .diagnostics.energies import diagnostic_columns, evaluate
from .geometry import surfaces
from .io.files import EnergyCSV, VTKSeries, atomic_write_text, plot_energy, write_json
from .models import MODELS
from .timestepping.ale import ALEStepper, SolveError

__all__ = ["Simulation", "RunFailed", "build_surface", "build_model", "prepare_output"]

def csv_columns(stepper) -> list[str]:
    return ["step", "t", "dt", *diagnostic_columns(stepper), "energy_residual", "area_drift",
            "t_assembly", "t_factorization", "t_solve", "t_step"]


class RunFailed(RuntimeError):
    """The run stopped on a numerical failure (message names step, t and what failed)."""


def build_surface(cfg: RunConfig) -> surfaces.Surface:
    """Γ_0 from ``[surface]`` (a bad mesh file raises ConfigError naming the file)."""
    sc = cfg.surface
    pert = [surfaces.Perturbation(p.l, p.m, p.amplitude) for p in sc.perturbation]
    if sc.shape == "sphere":
        return surfaces.sphere(sc.radius, sc.maxh, pert)
    if sc.shape == "ellipsoid":
        return surfaces.ellipsoid(sc.axes, sc.maxh, pert)
    from .geometry.meshfile import SurfaceFileError

    try:
        return surfaces.from_file(sc.path)
    except SurfaceFileError as exc:
        raise ConfigError(f"surface.path: {exc}") from None


def build_model(cfg: RunConfig):
    return MODELS[cfg.model.name](cfg.model.params())


def prepare_output(out: Path, force: bool) -> None:
    """Refuse to overwrite a non-empty folder unless ``force``."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output '{out}' exists and is not a directory")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise ConfigError(f"output directory '{out}' exists and is not empty (use --force to overwrite)")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


@dataclass
class Simulation:
    """A configured run writing into ``out`` (see README "Outputs")."""

    cfg: RunConfig
    out: Path
    progress: bool = True
    surface: surfaces.Surface = field(init=False)

    def __post_init__(self):
        self.out = Path(self.out)
        self.surface = build_surface(self.cfg)
        self.model = build_model(self.cfg)
        self.stepper = ALEStepper(self.model, self.surface, self.cfg.time.dt,
                                  area_correction=self.cfg.solver.area_correction,
                                  inverse=_available_inverse(self.cfg.solver.inverse),
                                  beta_iterations=self.cfg.solver.beta_iterations)
        ic = self.cfg.initial
        self.stepper.initialize(ic.velocity, ic.angular_velocity, beta=ic.beta)
        self.summary: dict = {}

    # ------------------------------------------------------------------
    def n_steps(self) -> int:
        tc = self.cfg.time
        n = int(math.ceil(tc.t_end / tc.dt - 1e-9))
        return min(n, tc.max_steps) if tc.max_steps is not None else n

    def run(self) -> dict:
        """Step to t_end, writing outputs as it goes. Raises RunFailed (outputs kept, status "failed")."""
        cfg, st, out = self.cfg, self.stepper, self.out
        atomic_write_text(out / "config.toml", dump_config(cfg))
        csv = EnergyCSV(out / "energy.csv", csv_columns(st))
        vtk = None
        if cfg.output.vtk_every:
            fields = {"V": st.Vn, "p": st.pn, "H": st.Hn}
            if st.has_beta:
                fields.update(beta=st.beta, K=st.gauss.K)
            vtk = VTKSeries(self.surface.mesh, fields, out / "paraview", cfg.output.vtk_subdivision)
        dt, nsteps = cfg.time.dt, self.n_steps()
        A0 = st.A0
        t0_wall = time.perf_counter()
        t = 0.0
        diag = evaluate(st)
        row = {"step": 0, "t": 0.0, "dt": dt, **diag, "energy_residual": 0.0, "area_drift": 0.0}
        csv.write(row)
        if vtk:
            vtk.write(0.0)
        self._summary("running", 0, t, diag, t0_wall)
        status, message, exc_out = "finished", "", None
        E_prev = diag["E_total"]
        max_increase = 0.0
        bar = _Progress(nsteps, enabled=self.progress)
        n = 0
        try:
            with bar:
                for n in range(1, nsteps + 1):
                    try:
                        tim = st.step()
                    except SolveError as exc:
                        raise RunFailed(f"step {n}, t={t + dt:.6g}: {exc}") from None
                    t = n * dt
                    diag = evaluate(st)
                    bad = [k for k, v in diag.items() if not math.isfinite(v)]
                    if bad:
                        raise RunFailed(f"step {n}, t={t:.6g}: non-finite {', '.join(bad)}")
                    if diag["inverted_elements"]:
                        raise RunFailed(f"step {n}, t={t:.6g}: {diag['inverted_elements']} inverted element(s)"
                                        f" (min angle {diag['min_angle_deg']:.3g} deg); reduce time.dt")
                    resid = (diag["E_total"] - E_prev) / dt + diag["dissipation"]
                    max_increase = max(max_increase, diag["E_total"] - E_prev)
                    E_prev = diag["E_total"]
                    row = {"step": n, "t": t, "dt": dt, **diag, "energy_residual": resid,
                           "area_drift": diag["area"] / A0 - 1.0, "t_assembly": tim.assembly,
                           "t_factorization": tim.factorization, "t_solve": tim.solve, "t_step": tim.total}
                    if n % cfg.output.csv_every == 0 or n == nsteps:
                        csv.write(row)
                    if vtk and (n % cfg.output.vtk_every == 0 or n == nsteps):
                        vtk.write(t)
                    bar.update(t, diag["U_H"])
                    if n % 50 == 0:
                        self._summary("running", n, t, diag, t0_wall)
        except RunFailed as exc:
            status, message, exc_out = "failed", str(exc), exc
        except KeyboardInterrupt as exc:
            status, message, exc_out = "interrupted", f"interrupted at step {n}, t={t:.6g}", exc
        finally:
            csv.close()
        if cfg.output.plot:
            plot_energy(out / "energy.csv", out / "energy.png", title=f"{self.model.name}: {out.name}")
        extra = {"max_energy_increase": max_increase}
        if message:
            extra["message"] = message
        self._summary(status, n if status == "finished" else n - (status == "failed"), t, diag, t0_wall, **extra)
        if exc_out is not None:
            raise exc_out
        return self.summary

    def _summary(self, status, steps, t, diag, t0_wall, **extra):
        self.summary = {
            "status": status, "t": t, "steps": steps, "wall_time_s": time.perf_counter() - t0_wall,
            "ndofs": self.stepper.fes.ndof, "model": self.model.name, "lipidflow_version": __version__,
            "U_H": diag["U_H"], "E_total": diag["E_total"], "area": diag["area"], "volume": diag["volume"],
            "area_initial": self.stepper.A0, "area_drift": diag["area"] / self.stepper.A0 - 1.0,
            "radius_equivalent": math.sqrt(diag["area"] / (4 * math.pi)),
            "min_angle_deg": diag["min_angle_deg"], "max_speed": diag["max_speed"], **extra,
        }
        for k in ("beta_min", "beta_mean", "beta_max"):
            if k in diag:
                self.summary[k] = diag[k]
        write_json(self.out / "summary.json", self.summary)


def _available_inverse(name: str) -> str:
    """PARDISO when MKL is loadable, else UMFPACK (with the choice recorded by the caller)."""
    if name != "pardiso":
        return name
    try:
        m = ngs.la.SparseMatrixd.CreateFromCOO([0], [0], [1.0], 1, 1)
        m.Inverse(inverse="pardiso")
        return "pardiso"
    except Exception:  # noqa: BLE001
        return "umfpack"


class _Progress:
    """rich progress bar showing t, U_H and ETA (silent when disabled)."""

    def __init__(self, total: int, enabled: bool = True):
        self.enabled, self.total = enabled, total

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self.p = Progress(TextColumn("[bold]lipidflow"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                              TextColumn("t={task.fields[t]:.4g}  U_H={task.fields[U]:.5g}"),
                              TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
            self.p.__enter__()
            self.task = self.p.add_task("run", total=self.total, t=0.0, U=float("nan"))
        return self

    def update(self, t, U):
        if self.enabled:
            self.p.update(self.task, advance=1, t=t, U=U)

    def __exit__(self, *exc):
        if self.enabled:
            self.p.__exit__(*exc)
        return False
