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
    return ["step", "t", "dt", *diagnostic_columns(stepper), "energy_residual", "area_drift"]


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


TIMING_COLUMNS = ["step", "t_assembly", "t_factorization", "t_solve", "t_beta", "t_step", "t_diagnostics"]


@dataclass
class Simulation:
    """A configured run writing into ``out`` (see README "Outputs"); ``resume=True`` continues from
    ``out/checkpoint.npz``."""

    cfg: RunConfig
    out: Path
    progress: bool = True
    resume: bool = False
    surface: surfaces.Surface = field(init=False)

    def __post_init__(self):
        self.out = Path(self.out)
        self.checkpoint_meta = None
        if self.resume:
            self._check_resumable()
        self.surface = build_surface(self.cfg)
        self.model = build_model(self.cfg)
        self.stepper = ALEStepper(self.model, self.surface, self.cfg.time.dt,
                                  area_correction=self.cfg.solver.area_correction,
                                  inverse=_available_inverse(self.cfg.solver.inverse),
                                  beta_iterations=self.cfg.solver.beta_iterations)
        ic = self.cfg.initial
        self.stepper.initialize(ic.velocity, ic.angular_velocity, beta=ic.beta)
        self.summary: dict = {}
        self.checkpoint_times: list[float] = []
        self.checkpoint_bytes = 0

    # ------------------------------------------------------------------ restart
    def _check_resumable(self) -> None:
        from .io.checkpoint import CHECKPOINT, config_fingerprint, load_checkpoint

        if not (self.out / CHECKPOINT).is_file():
            raise ConfigError(f"--resume: no checkpoint in '{self.out}' (expected {self.out / CHECKPOINT})")
        try:
            arrays, meta = load_checkpoint(self.out)
        except Exception as exc:  # noqa: BLE001 - any unreadable checkpoint is an input error
            raise ConfigError(f"--resume: checkpoint '{self.out / CHECKPOINT}' is unreadable: {exc}") from None
        fp, mine = config_fingerprint(self.cfg.model_dump(exclude_none=True))
        if meta.get("config_fingerprint") != fp:
            theirs = meta.get("config", {})
            diff = sorted(f"{sec}.{k}" for sec in set(mine) | set(theirs)
                          for k in set(mine.get(sec, {})) | set(theirs.get(sec, {}))
                          if mine.get(sec, {}).get(k) != theirs.get(sec, {}).get(k))
            raise ConfigError(f"--resume: checkpoint in '{self.out}' was written by another config "
                              f"(differs in: {', '.join(diff) or 'unknown'})")
        self._ckpt_arrays, self.checkpoint_meta = arrays, meta

    def _write_checkpoint(self, step: int, t: float, E_prev: float, max_increase: float, halvings: int) -> None:
        from .io.checkpoint import config_fingerprint, save_checkpoint

        t0 = time.perf_counter()
        fp, cfgd = config_fingerprint(self.cfg.model_dump(exclude_none=True))
        meta = {"step": step, "t": t, "E_prev": E_prev, "max_increase": max_increase, "halvings": halvings,
                "config_fingerprint": fp, "config": cfgd, "lipidflow_version": __version__,
                "vtk_frames": self.vtk.frames if self.vtk else [], "wall_time_s": self._wall()}
        _, self.checkpoint_bytes = save_checkpoint(self.out, self.stepper.state_arrays(), meta)
        self.checkpoint_times.append(time.perf_counter() - t0)

    # ------------------------------------------------------------------
    def _wall(self) -> float:
        return self._wall_offset + time.perf_counter() - self._t0_wall

    def run(self) -> dict:
        """Step to t_end, writing outputs as it goes.

        Raises RunFailed (outputs and last good checkpoint kept, status "failed") or KeyboardInterrupt
        (after checkpointing; SIGINT/SIGTERM finish the current step first).
        """
        import signal

        cfg, st, out = self.cfg, self.stepper, self.out
        # signals are only recorded from here on: the loop stops after a complete step (no torn state)
        stop = {"signal": None}

        def _graceful(signum, frame):
            if stop["signal"] is not None:  # second signal: stop now
                raise KeyboardInterrupt
            stop["signal"] = signal.Signals(signum).name

        old = {sig: signal.signal(sig, _graceful) for sig in (signal.SIGINT, signal.SIGTERM)}
        self._t0_wall, self._wall_offset = time.perf_counter(), 0.0
        resume_step = None
        if self.checkpoint_meta is not None:
            meta = self.checkpoint_meta
            st.load_state(self._ckpt_arrays)
            resume_step, t, E_prev = meta["step"], meta["t"], meta["E_prev"]
            max_increase, halvings = meta["max_increase"], meta["halvings"]
            self._wall_offset = meta.get("wall_time_s", 0.0)
        else:
            t, max_increase, halvings = 0.0, 0.0, 0
        atomic_write_text(out / "config.toml", dump_config(cfg))
        csv = EnergyCSV(out / "energy.csv", csv_columns(st), resume_after=resume_step)
        tcsv = EnergyCSV(out / "timings.csv", TIMING_COLUMNS, resume_after=resume_step)
        self.vtk = None
        if cfg.output.vtk_every:
            fields = {"V": st.Vn, "p": st.pn, "H": st.Hn}
            if st.has_beta:
                fields.update(beta=st.beta, K=st.gauss.K)
            frames = self.checkpoint_meta["vtk_frames"] if self.checkpoint_meta else []
            self.vtk = VTKSeries(self.surface.mesh, fields, out / "paraview", cfg.output.vtk_subdivision, frames)
        A0 = st.A0
        diag = evaluate(st)
        n = st.step_count
        if resume_step is None:
            csv.write({"step": 0, "t": 0.0, "dt": st.dt, **diag, "energy_residual": 0.0, "area_drift": 0.0})
            if self.vtk:
                self.vtk.write(0.0, 0)
            E_prev = diag["E_total"]
        self._summary("running", n, t, diag)
        t_end, max_steps = cfg.time.t_end, cfg.time.max_steps
        status, message, exc_out = "finished", "", None
        bar = _Progress(self._estimate_steps(t, st.dt), enabled=self.progress)
        try:
            with bar:
                while t < t_end * (1 - 1e-12) - 1e-14 and (max_steps is None or n < max_steps):
                    if stop["signal"]:
                        raise KeyboardInterrupt
                    snapshot = st.state_arrays() if cfg.time.on_failure == "halve_dt" else None
                    try:
                        tim, diag, t_diag = self._one_step(n + 1, t)
                    except RunFailed as exc:
                        if snapshot is None or halvings >= cfg.time.max_halvings:
                            extra = "" if snapshot is None else f" (after {halvings} halvings of dt)"
                            raise RunFailed(f"{exc}{extra}") from None
                        st.load_state(snapshot)
                        halvings += 1
                        st.set_dt(st.dt / 2)
                        _log(out, f"step {n + 1}, t={t:.6g}: {exc}; retrying with dt={st.dt:.6g}")
                        continue
                    n, dt = n + 1, st.tau_prev.Get()
                    t += dt
                    resid = (diag["E_total"] - E_prev) / dt + diag["dissipation"]
                    max_increase = max(max_increase, diag["E_total"] - E_prev)
                    E_prev = diag["E_total"]
                    last = not (t < t_end * (1 - 1e-12) - 1e-14 and (max_steps is None or n < max_steps))
                    if n % cfg.output.csv_every == 0 or last:
                        csv.write({"step": n, "t": t, "dt": dt, **diag, "energy_residual": resid,
                                   "area_drift": diag["area"] / A0 - 1.0})
                    tcsv.write({"step": n, "t_assembly": tim.assembly, "t_factorization": tim.factorization,
                                "t_solve": tim.solve, "t_beta": tim.extras.get("t_beta", 0.0),
                                "t_step": tim.total, "t_diagnostics": t_diag})
                    if self.vtk and (n % cfg.output.vtk_every == 0 or last):
                        self.vtk.write(t, n)
                    if cfg.output.checkpoint_every and n % cfg.output.checkpoint_every == 0:
                        self._write_checkpoint(n, t, E_prev, max_increase, halvings)
                    bar.update(t, diag["U_H"])
                    if n % 50 == 0:
                        self._summary("running", n, t, diag)
            self._write_checkpoint(n, t, E_prev, max_increase, halvings)
        except RunFailed as exc:
            status, message, exc_out = "failed", str(exc), exc
        except KeyboardInterrupt as exc:
            self._write_checkpoint(n, t, E_prev, max_increase, halvings)
            status, exc_out = "interrupted", exc
            message = f"{stop['signal'] or 'SIGINT'} at step {n}, t={t:.6g}; resume with --resume"
        finally:
            csv.close()
            tcsv.close()
            for sig, h in old.items():
                signal.signal(sig, h)
        if cfg.output.plot:
            plot_energy(out / "energy.csv", out / "energy.png", title=f"{self.model.name}: {out.name}")
        extra = {"max_energy_increase": max_increase, "dt_halvings": halvings, "dt_final": st.dt}
        if self.checkpoint_times:
            extra.update(checkpoint_s_mean=sum(self.checkpoint_times) / len(self.checkpoint_times),
                         checkpoint_bytes=self.checkpoint_bytes)
        if message:
            extra["message"] = message
        self._summary(status, n, t, diag, **extra)
        if exc_out is not None:
            raise exc_out
        return self.summary

    def _one_step(self, n: int, t: float):
        """One step plus its checks; raises RunFailed naming step, t and the failed quantity."""
        st, dt = self.stepper, self.stepper.dt
        try:
            tim = st.step()
        except SolveError as exc:
            raise RunFailed(f"step {n}, t={t + dt:.6g}: {exc}") from None
        t0 = time.perf_counter()
        diag = evaluate(st)
        t_diag = time.perf_counter() - t0
        bad = [k for k, v in diag.items() if not math.isfinite(v)]
        if bad:
            raise RunFailed(f"step {n}, t={t + dt:.6g}: non-finite {', '.join(bad)}")
        if diag["inverted_elements"]:
            raise RunFailed(f"step {n}, t={t + dt:.6g}: {diag['inverted_elements']} inverted element(s) "
                            f"(min angle {diag['min_angle_deg']:.3g} deg); reduce time.dt")
        if diag["min_angle_deg"] < self.cfg.solver.min_angle_deg:
            raise RunFailed(f"step {n}, t={t + dt:.6g}: mesh quality collapsed: min angle "
                            f"{diag['min_angle_deg']:.3g} deg < solver.min_angle_deg = {self.cfg.solver.min_angle_deg:g}")
        return tim, diag, t_diag

    def _estimate_steps(self, t, dt) -> int:
        tc = self.cfg.time
        n = self.stepper.step_count + int(math.ceil(max(tc.t_end - t, 0.0) / dt - 1e-9))
        return min(n, tc.max_steps) if tc.max_steps is not None else n

    def _summary(self, status, steps, t, diag, **extra):
        self.summary = {
            "status": status, "t": t, "steps": steps, "wall_time_s": self._wall(),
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


def _log(out: Path, msg: str) -> None:
    """Append a line to ``run.log`` (and stderr): what the run decided on its own (dt halvings)."""
    import sys

    with open(out / "run.log", "a") as fh:
        fh.write(msg + "\n")
    print(f"lipidflow: {msg}", file=sys.stderr)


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
