"""The paper's figures as commands (``lipidflow figure results|double-well|ldg-density``), headless.

* :func:`figure_results` — Fig. results: the relaxation of the l=5, m=3, A=0.5 perturbed unit sphere for the
  four models (BE blue, NSH H0 = 0 apricot, LH green, NSH H0 = −1.77 red). Each run goes through
  :class:`~lipidflow.simulation.Simulation` into ``DIR/<name>/`` (a :class:`SnapshotSimulation` that also keeps
  the surface when U_H first falls to the snapshot levels, in ``snapshots.npz``); finished runs with the same
  config are reused. Then ``DIR/fig_results.png`` (and ``.pdf``): log–log U_H(t) and the snapshots coloured by β.
* :func:`figure_double_well` — Fig. DW: f_{ϖ,â}(β) of eq. DW.
* :func:`figure_ldg_density` — Fig. LdGInBetaAndH: the density of eq. LdGReduced__hatH0_equals_0.

Rendering is matplotlib only (Agg canvas, ``mpl_toolkits.mplot3d``): no display, no OpenGL.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .config import ConfigError, RunConfig, apply_overrides, parse_config, read_toml
from .models.parameters import TWO_THIRDS, double_well
from .simulation import RunFailed, Simulation, prepare_output

__all__ = ["RESULTS_RUNS", "PRESETS", "Preset", "ResultsRun", "SnapshotRecorder", "SnapshotSimulation",
           "results_configs", "plan_results", "run_results", "draw_results", "figure_results",
           "double_well_curves", "ldg_density", "ldg_density_curves", "figure_double_well", "figure_ldg_density",
           "check_outputs", "beta_colormap", "render_surface", "first_crossing", "crossing_time", "run_metrics"]

# ----------------------------------------------------------------------------------------------------------
# Fig. results: runs
# ----------------------------------------------------------------------------------------------------------
BLUE, APRICOT, GREEN, RED = "#1F5FAD", "#E8956B", "#2E9A48", "#C8252C"
BETA_LOW, BETA_HIGH = 0.35, 0.67                     # caption: light yellow (0.35) … dark orange (0.67)
BETA_LOW_COLOUR, BETA_HIGH_COLOUR = "#FFF7BC", "#C04A02"

#: U_H levels of the snapshots after the initial one (caption: 19.96 = initial, 17, 11.5, 10, 5.03 = equilibrium)
SNAPSHOT_LEVELS = (17.0, 11.5, 10.0)
PAPER_INITIAL_U_H, PAPER_EQUILIBRIUM_U_H = 19.96, 5.03

FLUID = {"immobility": "jaumann", "rho": 1.0, "upsilon": 1.0, "xi": 0.0, "M": 1.0}  # Φ: NUMERICS.md §12 default


@dataclass(frozen=True)
class ResultsRun:
    """One curve of Fig. results: folder name, legend label, colour and the ``[model]`` table."""

    name: str
    label: str
    colour: str
    model: dict


RESULTS_RUNS: tuple[ResultsRun, ...] = (
    ResultsRun("be", "Beris–Edwards", BLUE, {"name": "be", "L": 0.1, "a": 0.0, "b": -27.0, "c": 13.5}),
    ResultsRun("nsh_sym", r"Navier–Stokes–Helfrich, $H_0=0$", APRICOT, {"name": "nsh", "kappa": 0.2, "H0": 0.0}),
    ResultsRun("lh", "Landau–Helfrich", GREEN,
               {"name": "lh", "L": 0.1, "kappa": 0.2, "kappa_bar": 0.2, "H0": -1.77, "H0_hat": 0.0,
                "varpi": 1.0, "a_hat": 0.0}),
    ResultsRun("nsh_asym", r"Navier–Stokes–Helfrich, $H_0=-1.77$", RED, {"name": "nsh", "kappa": 0.2, "H0": -1.77}),
)


@dataclass(frozen=True)
class Preset:
    """Resolution of the Fig. results runs: mesh size, time step, end time per run, ParaView cadence."""

    maxh: float
    dt: float
    t_end: dict
    vtk_every: int = 0
    description: str = ""


PRESETS: dict[str, Preset] = {
    # at maxh 0.3 all four are within 0.5 % of their equilibrium U_H by t = 2 (BE, LH overshoot to ~5.2 and
    # come back by t ~ 1.5); t_end = 3 leaves a margin
    "demo": Preset(0.3, 1e-2, {r.name: 3.0 for r in RESULTS_RUNS}, vtk_every=50,
                   description="maxh 0.3, dt 1e-2 (about 4.5k DOFs; <= 10 min on 2 cores)"),
    "paper": Preset(0.1, 1e-3, {r.name: 10.0 for r in RESULTS_RUNS}, vtk_every=100,
                    description="maxh 0.1, dt 1e-3, t_end 10 (about 40k DOFs, 10^4 steps per run: many hours)"),
    # hidden: the CI check of the command (seconds)
    "tiny": Preset(0.45, 1e-2, {r.name: 0.05 for r in RESULTS_RUNS}, vtk_every=0, description="test only"),
}
PUBLIC_PRESETS = ("demo", "paper")


def results_configs(preset: str = "demo", *, maxh: float | None = None, dt: float | None = None,
                    t_end: float | None = None, overrides: Sequence[str] = ()) -> dict[str, RunConfig]:
    """The four validated run configs of Fig. results (name → RunConfig), in the order of RESULTS_RUNS.

    ``maxh``, ``dt``, ``t_end`` replace the preset's values; ``overrides`` are ``--set KEY=VALUE`` items applied to
    every run (e.g. ``model.immobility=material``; a model key one of the models lacks is an error).
    """
    if preset not in PRESETS:
        raise ConfigError(f"--preset: must be one of {', '.join(PUBLIC_PRESETS)} (got {preset!r})")
    p = PRESETS[preset]
    out = {}
    for run in RESULTS_RUNS:
        data = {
            "surface": {"shape": "sphere", "radius": 1.0, "maxh": float(p.maxh if maxh is None else maxh),
                        "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
            "model": {**run.model, **FLUID},
            "initial": {"velocity": [0.0, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 0.0], "beta": TWO_THIRDS},
            "time": {"dt": float(p.dt if dt is None else dt), "t_end": float(p.t_end[run.name] if t_end is None else t_end)},
            "output": {"csv_every": 1, "vtk_every": p.vtk_every, "plot": True},
        }
        source = f"figure results ({run.name})"
        out[run.name] = parse_config(apply_overrides(data, list(overrides), source), source)
    return out


# ----------------------------------------------------------------------------------------------------------
# snapshots during a run
# ----------------------------------------------------------------------------------------------------------
def _lattice(k: int):
    """Reference-triangle points (i/k, j/k), i + j ≤ k, and the k² sub-triangles (same orientation as the
    corners (0,0), (1,0), (0,1) of ``Surface.vertex_positions``)."""
    idx, pts = {}, []
    for j in range(k + 1):
        for i in range(k + 1 - j):
            idx[i, j] = len(pts)
            pts.append((i / k, j / k))
    tris = []
    for j in range(k):
        for i in range(k - j):
            tris.append((idx[i, j], idx[i + 1, j], idx[i, j + 1]))
            if i + j < k - 1:
                tris.append((idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]))
    return pts, np.array(tris, dtype=int)


def first_crossing(values: Sequence[float], level: float) -> int | None:
    """Index of the first entry ≤ level, or the entry before it when that one is nearer to ``level``.

    ``None`` if the level is never reached. (The snapshots' U_H levels are hit only to the nearest step.)
    """
    v = np.asarray(values, dtype=float)
    hit = np.flatnonzero(v <= level)
    if hit.size == 0:
        return None
    n = int(hit[0])
    if n > 0 and abs(v[n - 1] - level) < abs(v[n] - level):
        return n - 1
    return n


def crossing_time(t: Sequence[float], values: Sequence[float], level: float) -> float | None:
    """The time at which a sampled curve first falls to ``level``: linear interpolation between the last sample
    above and the first sample at or below it (``t[0]`` if already there at the start; ``None`` if never).

    Used for the times to U_H = 17, 11.5, 10 of Fig. results; later re-crossings (U_H is not monotone) are
    ignored: only the first downward crossing counts.
    """
    t, v = np.asarray(t, dtype=float), np.asarray(values, dtype=float)
    if t.shape != v.shape or t.ndim != 1:
        raise ValueError("t and values must be 1-d arrays of the same length")
    hit = np.flatnonzero(v <= level)
    if hit.size == 0:
        return None
    n = int(hit[0])
    if n == 0:
        return float(t[0])
    t0, t1, v0, v1 = t[n - 1], t[n], v[n - 1], v[n]
    return float(t0 + (t1 - t0) * (v0 - level) / (v0 - v1))


class SnapshotRecorder:
    """Keeps the surface of an :class:`~lipidflow.timestepping.ale.ALEStepper` at given U_H levels.

    A snapshot is the curved P2 surface sampled on a k-fold subdivided lattice of each element (flat
    sub-triangles, ``tris`` of shape (N, 3, 3)) with β at their corners (``beta``, (N, 3)). ``start()`` takes the
    initial one (t = 0); ``before_step()``/``after_step()`` around every step take, for each level, the first
    state with U_H ≤ level — the nearer to the level of that step and the one before it, so the levels are reached
    only approximately (to the nearest step); ``finish()`` takes the final state. A step that the run later
    rolls back (a retry with a smaller τ restores ``stepper.step_count``) is forgotten, with its snapshots.
    """

    def __init__(self, stepper, levels: Sequence[float] = SNAPSHOT_LEVELS, subdivision: int | None = None):
        import ngsolve as ngs

        self.stepper = stepper
        self.levels = tuple(sorted(levels, reverse=True))
        surface = stepper.surface
        n_el = surface.mesh.GetNE(ngs.BND)
        if subdivision is None:  # about 4000 sub-triangles: smooth silhouettes, fast to draw
            subdivision = int(np.clip(round(math.sqrt(4000 / max(n_el, 1))), 1, 4))
        self.k = subdivision
        pts, self._sub = _lattice(subdivision)
        self._ir, self._npts = ngs.IntegrationRule(pts, [0.0] * len(pts)), len(pts)
        self._U = 0.5 * stepper.model.helfrich_kappa * stepper.Hn ** 2
        self.snapshots: list[dict] = []
        self._pending = list(self.levels)
        self._times: dict[int, float] = {}    # step → t (sums the τ actually used)
        self._recent: dict[int, dict] = {}    # step → capture, the last few steps
        self._dt = stepper.dt

    def U_H(self) -> float:
        return float(self.stepper.surface.integrate(self._U, 8))

    def capture(self, key: str, t: float) -> dict:
        import ngsolve as ngs

        st = self.stepper
        mpts = st.surface.mesh.MapToAllElements({ngs.ET.TRIG: self._ir}, ngs.BND)
        X = np.asarray(st.surface.position(mpts)).reshape(-1, self._npts, 3)
        if st.has_beta:
            b = np.asarray(st.beta(mpts)).reshape(-1, self._npts)
        else:
            b = np.full(X.shape[:2], TWO_THIRDS)  # NSH: β ≡ 2/3
        return {"key": key, "t": t, "step": st.step_count, "U_H": self.U_H(),
                "tris": X[:, self._sub].reshape(-1, 3, 3).astype(np.float32),
                "beta": b[:, self._sub].reshape(-1, 3).astype(np.float32)}

    def start(self) -> None:
        n = self.stepper.step_count
        self._times[n] = 0.0
        snap = self.capture("initial", 0.0)
        self.snapshots.append(snap)
        self._recent[n] = snap
        self._take_reached(snap, None, n)

    def before_step(self) -> None:
        self._dt = self.stepper.dt

    def _forget_from(self, n: int) -> None:
        """Drop what was decided at steps ≥ n (rolled back)."""
        keep = []
        for s in self.snapshots:
            if s.get("decided_at", -1) >= n:
                self._pending.append(s["level"])
            else:
                keep.append(s)
        self.snapshots = keep
        self._pending.sort(reverse=True)
        for d in (self._times, self._recent):
            for k in [k for k in d if k >= n]:
                del d[k]

    def _take_reached(self, snap: dict, prev: dict | None, n: int) -> None:
        while self._pending and snap["U_H"] <= self._pending[0]:
            level = self._pending.pop(0)
            pick = prev if prev is not None and abs(prev["U_H"] - level) < abs(snap["U_H"] - level) else snap
            self.snapshots.append({**pick, "key": f"U_H={level:g}", "level": level, "decided_at": n})

    def after_step(self) -> None:
        n = self.stepper.step_count
        self._forget_from(n)
        t = self._times.get(n - 1, (n - 1) * self._dt) + self._dt
        self._times[n] = t
        if not self._pending:  # all levels taken: nothing to look at until the final state
            return
        snap = self.capture("step", t)
        if math.isfinite(snap["U_H"]):
            self._take_reached(snap, self._recent.get(n - 1), n)
        self._recent[n] = snap
        for k in [k for k in self._recent if k < n - 2]:
            del self._recent[k]

    def finish(self) -> None:
        n = self.stepper.step_count
        self.snapshots.append(self.capture("final", self._times.get(n, n * self._dt)))

    def save(self, path: Path) -> None:
        """``snapshots.npz``: keys, levels (NaN for initial/final), t, step, U_H and tris_i, beta_i; atomic."""
        snaps = self.snapshots
        arrays = {
            "keys": np.array([s["key"] for s in snaps]),
            "levels": np.array([s.get("level", np.nan) for s in snaps], dtype=float),
            "t": np.array([s["t"] for s in snaps], dtype=float),
            "step": np.array([s["step"] for s in snaps], dtype=int),
            "U_H": np.array([s["U_H"] for s in snaps], dtype=float),
            "subdivision": np.array(self.k),
        }
        for i, s in enumerate(snaps):
            arrays[f"tris_{i}"], arrays[f"beta_{i}"] = s["tris"], s["beta"]
        path = Path(path)
        tmp = path.with_name(f".{path.stem}.tmp.npz")
        try:
            np.savez_compressed(tmp, **arrays)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def load_snapshots(path: Path) -> dict[str, dict]:
    """``snapshots.npz`` → {key: {t, step, U_H, level, tris, beta}} (keys: initial, U_H=17, …, final)."""
    with np.load(path) as z:
        out = {}
        for i, key in enumerate(z["keys"]):
            out[str(key)] = {"t": float(z["t"][i]), "step": int(z["step"][i]), "U_H": float(z["U_H"][i]),
                             "level": float(z["levels"][i]), "tris": z[f"tris_{i}"], "beta": z[f"beta_{i}"]}
    return out


@dataclass
class SnapshotSimulation(Simulation):
    """A :class:`Simulation` that also writes ``snapshots.npz`` (see :class:`SnapshotRecorder`) when it finishes.

    It wraps ``stepper.step`` (after each step the recorder looks at U_H); every other output is the
    Simulation's own.
    """

    levels: tuple = SNAPSHOT_LEVELS
    subdivision: int | None = None
    recorder: SnapshotRecorder = field(init=False)

    def __post_init__(self):
        super().__post_init__()
        self.recorder = SnapshotRecorder(self.stepper, self.levels, self.subdivision)
        step = self.stepper.step

        def step_and_record(*args, **kwargs):
            self.recorder.before_step()
            timings = step(*args, **kwargs)
            self.recorder.after_step()
            return timings

        self.stepper.step = step_and_record

    def run(self) -> dict:
        self.recorder.start()
        summary = super().run()  # raises RunFailed / KeyboardInterrupt: no snapshots.npz then
        self.recorder.finish()
        self.recorder.save(self.out / "snapshots.npz")
        return summary


# ----------------------------------------------------------------------------------------------------------
# planning, running, reusing
# ----------------------------------------------------------------------------------------------------------
def _comparable(cfg: RunConfig) -> dict:
    return cfg.model_dump(exclude={"meta", "output"})


def run_state(folder: Path, cfg: RunConfig) -> tuple[str, str]:
    """("new" | "reuse" | "conflict", reason) for the run folder of ``cfg``."""
    folder = Path(folder)
    if not folder.exists() or (folder.is_dir() and not any(folder.iterdir())):
        return "new", ""
    if not folder.is_dir():
        return "conflict", "exists and is not a directory"
    try:
        summary = json.loads((folder / "summary.json").read_text())
        stored = parse_config(read_toml(folder / "config.toml", "config file"), str(folder / "config.toml"))
    except (OSError, ValueError, ConfigError):
        return "conflict", "holds no readable summary.json/config.toml"
    if summary.get("status") != "finished":
        return "conflict", f"holds an unfinished run (status {summary.get('status')!r})"
    if _comparable(stored) != _comparable(cfg):
        return "conflict", "holds a finished run with a different config"
    if not (folder / "snapshots.npz").is_file():
        return "conflict", "holds a finished run without snapshots.npz"
    return "reuse", ""


@dataclass
class ResultsPlan:
    out: Path
    configs: dict[str, RunConfig]
    states: dict[str, str]

    def folder(self, name: str) -> Path:
        return self.out / name


def check_outputs(paths: Sequence[Path], force: bool) -> None:
    """ConfigError (exit 2) if one of the figure files exists and ``force`` is not set."""
    for p in paths:
        parent = Path(p).parent
        if parent.exists() and not parent.is_dir():
            raise ConfigError(f"output '{parent}' exists and is not a directory")
        if Path(p).exists() and not force:
            raise ConfigError(f"output '{p}' exists (use --force to overwrite)")


def plan_results(out: Path, configs: dict[str, RunConfig], force: bool = False) -> ResultsPlan:
    """Decide per run: reuse a finished run with the same config, run anew, or (a conflicting folder) refuse
    without ``force`` (ConfigError naming the folder) / rerun with it."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output '{out}' exists and is not a directory")
    states = {}
    for name, cfg in configs.items():
        state, why = run_state(out / name, cfg)
        if state == "conflict":
            if not force:
                raise ConfigError(f"run folder '{out / name}' {why} (use --force to rerun it)")
            state = "rerun"
        states[name] = state
    return ResultsPlan(out, configs, states)


def _run_one(name: str, cfg_data: dict, folder: str, threads: int = 0) -> dict:
    """Worker: one SnapshotSimulation into ``folder`` (emptied first). Returns the summary."""
    if threads:
        import ngsolve as ngs

        ngs.SetNumThreads(threads)
    cfg = parse_config(cfg_data, f"figure results ({name})")
    folder = Path(folder)
    prepare_output(folder, force=True)
    return SnapshotSimulation(cfg, folder, progress=False).run()


def _n_steps(cfg: RunConfig) -> int:
    return int(math.ceil(cfg.time.t_end / cfg.time.dt - 1e-9))


def _status_line(folder: Path) -> str:
    try:
        s = json.loads((folder / "summary.json").read_text())
        return f"t={s['t']:.3g} U_H={s['U_H']:.4g}"
    except (OSError, ValueError, KeyError):
        return "starting"


def run_results(plan: ResultsPlan, jobs: int = 2, echo: Callable[[str], None] | None = None,
                poll_s: float = 30.0) -> dict[str, dict]:
    """Run the runs the plan needs (``jobs`` at a time in spawned processes; ``jobs`` = 1: in this process).

    Returns name → summary for all four. Raises RunFailed naming the model(s) after the others have finished.
    """
    echo = echo or (lambda _msg: None)
    plan.out.mkdir(parents=True, exist_ok=True)
    summaries, todo = {}, []
    for name, state in plan.states.items():
        if state == "reuse":
            summaries[name] = json.loads((plan.folder(name) / "summary.json").read_text())
            echo(f"{name}: reusing the finished run in {plan.folder(name)}")
        else:
            todo.append(name)
    failures = []
    if todo and jobs <= 1:
        for name in todo:
            echo(f"{name}: running ({_n_steps(plan.configs[name])} steps)")
            try:
                summaries[name] = _run_one(name, plan.configs[name].model_dump(), str(plan.folder(name)))
            except RunFailed as exc:
                failures.append(f"{name}: {exc}")
                continue
            echo(f"{name}: finished in {summaries[name]['wall_time_s']:.0f} s, U_H={summaries[name]['U_H']:.4g}")
    elif todo:
        import multiprocessing as mp
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        threads = max(1, (os.cpu_count() or 1) // jobs)
        with ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=mp.get_context("spawn")) as pool:
            futures = {}
            try:
                # longest first (BE/LH steps cost ~1.5 NSH steps): two workers then finish together
                todo.sort(key=lambda nm: -_n_steps(plan.configs[nm]) * (1.5 if plan.configs[nm].model.name != "nsh"
                                                                        else 1.0))
                for name in todo:
                    futures[pool.submit(_run_one, name, plan.configs[name].model_dump(), str(plan.folder(name)),
                                        threads)] = name
                    echo(f"{name}: queued ({_n_steps(plan.configs[name])} steps)")
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=poll_s, return_when=FIRST_COMPLETED)
                    for fut in done:
                        name = futures[fut]
                        try:
                            summaries[name] = fut.result()
                            echo(f"{name}: finished in {summaries[name]['wall_time_s']:.0f} s, "
                                 f"U_H={summaries[name]['U_H']:.4g}")
                        except RunFailed as exc:
                            failures.append(f"{name}: {exc}")
                    if pending and not done:
                        echo("  " + "; ".join(f"{futures[f]}: {_status_line(plan.folder(futures[f]))}"
                                              for f in sorted(pending, key=lambda f: todo.index(futures[f]))))
            except KeyboardInterrupt:
                for fut in futures:
                    fut.cancel()
                raise
    if failures:
        raise RunFailed("; ".join(failures))
    return {name: summaries[name] for name in plan.configs}


# ----------------------------------------------------------------------------------------------------------
# drawing
# ----------------------------------------------------------------------------------------------------------
def beta_colormap():
    """Light yellow (β = 0.35) → dark orange (β = 0.67), clipped at both ends: (cmap, norm)."""
    from matplotlib.colors import LinearSegmentedColormap, Normalize

    cmap = LinearSegmentedColormap.from_list("beta", [BETA_LOW_COLOUR, BETA_HIGH_COLOUR])
    return cmap, Normalize(BETA_LOW, BETA_HIGH, clip=True)


def _view_dir(elev: float, azim: float) -> np.ndarray:
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def render_surface(tris: np.ndarray, beta: np.ndarray, *, extent: float = 1.5, size_px: int = 420,
                   elev: float = 22.0, azim: float = -58.0) -> np.ndarray:
    """RGBA image (size_px²) of a closed triangulated surface, faces coloured by their mean corner β.

    Orthographic view from (elev, azim), cube [−extent, extent]³, Lambert + ambient light, back faces culled
    (exact for a closed surface), no axes. Pure Agg: no display needed.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris = np.asarray(tris, dtype=float)
    area_n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n = area_n / (np.linalg.norm(area_n, axis=1, keepdims=True) + 1e-300)
    c = tris.mean(axis=1)
    if np.sum(np.einsum("ij,ij->i", n, c - c.mean(axis=0))) < 0:  # outward
        n, area_n = -n, -area_n
    view = _view_dir(elev, azim)
    front = n @ view > -1e-3
    # smooth shading: light each face with the mean of its corners' (area-weighted) vertex normals
    scale = max(float(np.abs(tris).max()), 1e-300)
    _, vid = np.unique(np.round(tris.reshape(-1, 3) / scale, 7), axis=0, return_inverse=True)
    vid = vid.reshape(-1)
    vn = np.zeros((vid.max() + 1, 3))
    np.add.at(vn, vid, np.repeat(area_n, 3, axis=0))
    vn /= np.linalg.norm(vn, axis=1, keepdims=True) + 1e-300
    ns = vn[vid].reshape(-1, 3, 3).mean(axis=1)
    ns /= np.linalg.norm(ns, axis=1, keepdims=True) + 1e-300
    cmap, norm = beta_colormap()
    rgb = cmap(norm(np.asarray(beta, dtype=float).mean(axis=1)))[:, :3]
    light = _view_dir(elev + 30.0, azim - 35.0)
    lam = np.clip(ns @ light, 0.0, 1.0)
    half = light + view
    half /= np.linalg.norm(half)
    spec = np.clip(ns @ half, 0.0, 1.0) ** 30
    shade = (0.48 + 0.52 * lam)[:, None]
    col = np.clip(rgb * shade + 0.22 * spec[:, None], 0.0, 1.0)[front]
    dpi = 100
    fig = Figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1), projection="3d")
    ax.set_proj_type("ortho")
    coll = Poly3DCollection(tris[front], facecolors=col, edgecolors=col, linewidths=0.6)  # no cracks
    ax.add_collection3d(coll)
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-extent, extent)
    ax.set_box_aspect((1, 1, 1), zoom=1.6)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    fig.patch.set_alpha(0.0)
    ax.patch.set_alpha(0.0)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def _read_energy(path: Path, keys: Sequence[str] | None = ("t", "U_H", "beta_min", "beta_max")
                 ) -> dict[str, np.ndarray]:
    """Columns of an energy.csv as arrays: those of ``keys`` that it has (None: all of them)."""
    import csv

    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    have = list(rows[0]) if rows else []
    keys = have if keys is None else [k for k in keys if k in have]
    return {k: np.array([float(r[k]) for r in rows]) for k in keys}


def run_metrics(folder: Path, levels: Sequence[float] = SNAPSHOT_LEVELS) -> dict:
    """The numbers of one finished Fig. results run (``folder`` holds energy.csv and summary.json).

    ``t_<level>``: first time U_H falls to each level (:func:`crossing_time`, linear interpolation; None if
    never); U_H at t = 0 and at the end; the area-equivalent radius sqrt(A/4π) and the volume-equivalent radius
    (3V/4π)^(1/3) at the end (equal for a sphere); β over the whole run and at the end (None for NSH, β ≡ 2/3);
    the largest |area drift|, the largest step-to-step increase of the total energy; cost (DOFs, steps, wall time).
    """
    folder = Path(folder)
    col = _read_energy(folder / "energy.csv", keys=None)
    summary = json.loads((folder / "summary.json").read_text())
    t, U = col["t"], col["U_H"]
    out = {f"t_{lv:g}": crossing_time(t, U, lv) for lv in levels}
    E = col["E_total"]
    out.update({
        "U_H_initial": float(U[0]), "U_H_final": float(U[-1]), "t_final": float(t[-1]),
        "R_area": math.sqrt(col["area"][-1] / (4 * math.pi)),
        "R_volume": float((3 * col["volume"][-1] / (4 * math.pi)) ** (1 / 3)),
        "area_final": float(col["area"][-1]), "volume_final": float(col["volume"][-1]),
        # NSH: no β columns (β ≡ 2/3) → None
        **({"beta_min": float(col["beta_min"].min()), "beta_max": float(col["beta_max"].max()),
            "beta_final_min": float(col["beta_min"][-1]), "beta_final_max": float(col["beta_max"][-1])}
           if "beta_min" in col else dict.fromkeys(("beta_min", "beta_max", "beta_final_min", "beta_final_max"))),
        "max_area_drift": float(np.abs(col["area_drift"]).max()),
        "max_energy_increase": float(max(np.diff(E).max(initial=0.0), 0.0)),
        "ndofs": int(summary["ndofs"]), "steps": int(summary["steps"]),
        "wall_time_s": float(summary["wall_time_s"]), "status": summary.get("status", "?"),
    })
    return out


def _save_figure(fig, paths: Sequence[Path]) -> None:
    """Write each path via a temporary name in the same folder and os.replace."""
    for p in paths:
        p = Path(p)
        tmp = p.with_name(f".{p.stem}.tmp{p.suffix}")
        try:
            fig.savefig(tmp, format=p.suffix.lstrip("."))
            os.replace(tmp, p)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def _paper_style():
    import matplotlib

    matplotlib.use("Agg", force=True)
    return {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 10, "legend.fontsize": 8,
            "xtick.labelsize": 8, "ytick.labelsize": 8, "mathtext.fontset": "cm", "font.family": "serif",
            "font.serif": ["DejaVu Serif"], "axes.linewidth": 0.8, "savefig.dpi": 200}


COLUMNS = (("initial", rf"$\mathfrak{{U}}_H={PAPER_INITIAL_U_H}$" + "\n(initial)"),
           *((f"U_H={lv:g}", rf"$\mathfrak{{U}}_H={lv:g}$" + "\n") for lv in SNAPSHOT_LEVELS),
           ("final", rf"$\mathfrak{{U}}_H={PAPER_EQUILIBRIUM_U_H}$" + "\n(equilibrium)"))


def draw_results(out: Path, runs: Sequence[ResultsRun] = RESULTS_RUNS, paths: Sequence[Path] | None = None,
                 title: str = "") -> list[Path]:
    """Fig. results from ``out/<name>/energy.csv`` and ``snapshots.npz``: writes ``out/fig_results.png``/``.pdf``.

    Left: log–log U_H(t) of the four runs (markers: the snapshots). Right: per run (row, framed in the run's
    colour) the surface at the initial state, at the first steps where U_H falls to 17, 11.5 and 10 (nearest step:
    the U_H actually shown is printed under each image) and at the final state, coloured by β.
    """
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable

    out = Path(out)
    paths = [out / "fig_results.png", out / "fig_results.pdf"] if paths is None else [Path(p) for p in paths]
    data = {r.name: (_read_energy(out / r.name / "energy.csv"), load_snapshots(out / r.name / "snapshots.npz"))
            for r in runs}
    extent = 1.02 * max(float(np.abs(s["tris"]).max()) for _, snaps in data.values() for s in snaps.values())
    with plt.rc_context(_paper_style()):
        ncol, nrow = len(COLUMNS), len(runs)
        fig = plt.figure(figsize=(12.0, 6.2))
        outer = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.45], wspace=0.10, left=0.06, right=0.995,
                                 bottom=0.085, top=0.91)
        ax = fig.add_subplot(outer[0])
        right = outer[1].subgridspec(nrow + 1, ncol, height_ratios=[1] * nrow + [0.07], hspace=0.30, wspace=0.04)
        t_min = math.inf
        for r in runs:
            e, snaps = data[r.name]
            ok = (e["t"] > 0) & (e["U_H"] > 0)
            t_min = min(t_min, float(e["t"][ok].min())) if ok.any() else t_min
            ax.loglog(e["t"][ok], e["U_H"][ok], color=r.colour, lw=1.6, label=r.label)
            ts = [(s["t"], s["U_H"]) for k, s in snaps.items() if s["t"] > 0 and k != "final"]
            if ts:
                ax.plot(*zip(*ts), "o", ms=4.5, mfc="white", mec=r.colour, mew=1.3, zorder=5)
        for lv in (*SNAPSHOT_LEVELS, PAPER_EQUILIBRIUM_U_H):
            ax.axhline(lv, color="0.55", lw=0.6, ls=(0, (3, 3)), zorder=0)
        _plain_log_ticks(ax, (4, PAPER_EQUILIBRIUM_U_H, 6, 7, 8, 10, 11.5, 14, 17, 20, 25))
        ax.set_xlabel(r"$t$")
        ax.set_ylabel(r"$\mathfrak{U}_H=\int_{\mathcal{S}}\frac{\kappa}{2}\mathcal{H}^2\,\mathrm{d}\mathcal{S}$")
        ax.grid(True, which="major", axis="x", alpha=0.25, lw=0.5)
        ax.legend(loc="lower left", frameon=False)
        if title:
            ax.set_title(title, loc="left")
        for i, r in enumerate(runs):
            _, snaps = data[r.name]
            for j, (key, header) in enumerate(COLUMNS):
                a = fig.add_subplot(right[i, j])
                a.set_xticks([])
                a.set_yticks([])
                a.set_box_aspect(1.0)
                for sp in a.spines.values():
                    sp.set_edgecolor(r.colour)
                    sp.set_linewidth(2.0)
                if i == 0:
                    a.set_title(header, fontsize=9, pad=4)
                s = snaps.get(key)
                if s is None:
                    a.text(0.5, 0.5, "not reached", ha="center", va="center", fontsize=8, color="0.4",
                           transform=a.transAxes)
                    continue
                a.imshow(render_surface(s["tris"], s["beta"], extent=extent), interpolation="antialiased")
                a.set_xlabel(rf"$t={s['t']:.3g}$, $\mathfrak{{U}}_H={s['U_H']:.4g}$", fontsize=7, labelpad=1.5)
        cmap, norm = beta_colormap()
        cax = fig.add_subplot(right[nrow, 1:ncol - 1])
        cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, orientation="horizontal")
        cb.set_ticks([0.35, 0.45, 0.55, 0.67])
        cb.set_label(r"$\beta$", labelpad=1)
        cb.ax.tick_params(labelsize=7)
        _save_figure(fig, paths)
        plt.close(fig)
    return paths


def _plain_log_ticks(ax, candidates) -> None:
    """Plain-number major ticks on a log y axis (those inside the data range), no minor labels."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    lo, hi = ax.get_ylim()
    ticks = [c for c in candidates if lo <= c <= hi]
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_major_formatter(lambda v, _pos: f"{v:g}")
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_minor_formatter(NullFormatter())


def figure_results(out: Path, preset: str = "demo", *, force: bool = False, jobs: int = 2,
                   maxh: float | None = None, dt: float | None = None, t_end: float | None = None,
                   overrides: Sequence[str] = (), echo: Callable[[str], None] | None = None) -> dict:
    """``lipidflow figure results``: plan (reuse finished runs with the same config), run, draw.

    Raises ConfigError (bad options; the figure exists without ``force``; a run folder holds another or an
    unfinished run without ``force``) before anything runs, RunFailed if a run fails. The U_H levels of the
    snapshots are reached only approximately (nearest step). Returns {"figure": [paths], "runs": {name: summary},
    "wall_time_s": …}.
    """
    t0 = time.perf_counter()
    out = Path(out)
    configs = results_configs(preset, maxh=maxh, dt=dt, t_end=t_end, overrides=overrides)
    paths = [out / "fig_results.png", out / "fig_results.pdf"]
    check_outputs(paths, force)
    plan = plan_results(out, configs, force)
    summaries = run_results(plan, jobs=jobs, echo=echo)
    title = (f"preset {preset}: maxh {configs['be'].surface.maxh:g}, "
             rf"$\tau$ = {configs['be'].time.dt:g}, $\Phi$ = {configs['be'].model.immobility}")
    draw_results(out, paths=paths, title=title)
    return {"figure": paths, "runs": summaries, "plan": plan.states, "wall_time_s": time.perf_counter() - t0}


# ----------------------------------------------------------------------------------------------------------
# Fig. DW and Fig. LdGInBetaAndH
# ----------------------------------------------------------------------------------------------------------
DW_VARPI = (0.5, 1.0, 2.0, 4.0)
DW_A_HAT = (0.0, 5.0, 10.0, 20.0)
BETA_RANGE = (-0.1, 0.9)


def _beta_grid(n: int) -> np.ndarray:
    return np.union1d(np.linspace(*BETA_RANGE, n), [0.0, TWO_THIRDS])  # contains β = 0 and β = 2/3 exactly


def double_well_curves(n: int = 401) -> dict:
    """The data of Fig. DW: {"beta", "left": [(ϖ, â=0, f)], "right": [(ϖ=1, â, f)]}, f = f_{ϖ,â}(β) (eq. DW).

    f_{ϖ,â}(2/3) = −ϖ (the minimum at the fully ordered state); β ∈ [−0.1, 0.9] with 0 and 2/3 on the grid.
    """
    beta = _beta_grid(n)
    return {"beta": beta,
            "left": [(w, 0.0, double_well(beta, w, 0.0)) for w in DW_VARPI],
            "right": [(1.0, a, double_well(beta, 1.0, a)) for a in DW_A_HAT]}


def ldg_density(beta, H, kappa: float = 5.0, H0: float = 1.0, varpi: float = 1.0, H0_hat: float = 0.0,
                a_hat: float = 0.0, kappa_bar: float = 0.0, K: float = 0.0):
    """Non-derivative density of the LH energy (eq. LH) at (β, H, K):
    9/4 β² (κ/2 (H − (Ĥ0 + 3/2 (H0 − Ĥ0) β))² − κ̄ K) + f_{ϖ,â}(β); with Ĥ0 = â = 0 that of
    eq. LdGReduced__hatH0_equals_0."""
    beta, H = np.asarray(beta, dtype=float), np.asarray(H, dtype=float)
    Hs = H0_hat + 1.5 * (H0 - H0_hat) * beta
    return 2.25 * beta**2 * (kappa / 2 * (H - Hs) ** 2 - kappa_bar * K) + double_well(beta, varpi, a_hat)


LDG = {"kappa": 5.0, "H0": 1.0, "varpi": 1.0}   # Fig. LdGInBetaAndH; L = κ̄ = Ĥ0 = â = 0
LDG_H = (0.0, 0.5, 1.0, 1.5, 2.0)
LDG_BETA = (0.2, 0.4, 0.6, TWO_THIRDS)
H_RANGE = (-0.5, 2.5)


def ldg_density_curves(n: int = 401) -> dict:
    """The data of Fig. LdGInBetaAndH: {"beta", "left": [(H, u(β))], "kappa0": u(β)|κ=0,
    "H", "right": [(β, u(H))]} with κ = 5, H0 = ϖ = 1, L = κ̄ = Ĥ0 = â = 0."""
    beta = _beta_grid(n)
    H = np.union1d(np.linspace(*H_RANGE, n), [LDG["H0"]])
    return {"beta": beta,
            "left": [(h, ldg_density(beta, h, **LDG)) for h in LDG_H],
            "kappa0": ldg_density(beta, 0.0, **{**LDG, "kappa": 0.0}),
            "H": H,
            "right": [(b, ldg_density(b, H, **LDG)) for b in LDG_BETA]}


def _two_panels():
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.5))
    fig.subplots_adjust(left=0.08, right=0.985, bottom=0.15, top=0.93, wspace=0.26)
    for a in axes:
        a.grid(True, alpha=0.25, lw=0.5)
        a.axhline(0.0, color="0.3", lw=0.6)
    return fig, axes


def _mark_ordered(ax):
    ax.axvline(TWO_THIRDS, color="0.45", lw=0.8, ls=(0, (4, 3)), zorder=0)
    ax.annotate(r"$\beta=\frac{2}{3}$", xy=(TWO_THIRDS, 1.0), xycoords=("data", "axes fraction"),
                xytext=(3, -12), textcoords="offset points", fontsize=8, color="0.3")


def _pick_colours(n):
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.85, n)]


def figure_double_well(out: Path, force: bool = False, n: int = 401) -> list[Path]:
    """Fig. DW into ``out/fig_double_well.png`` / ``.pdf``: left â = 0, ϖ ∈ {0.5, 1, 2, 4} (minimum −ϖ at
    β = 2/3); right ϖ = 1, â ∈ {0, 5, 10, 20} (â > 0: a minimum at β = 0; â = 0: an inflection point)."""
    import matplotlib.pyplot as plt

    out = Path(out)
    paths = [out / "fig_double_well.png", out / "fig_double_well.pdf"]
    check_outputs(paths, force)
    d = double_well_curves(n)
    beta = d["beta"]
    with plt.rc_context(_paper_style()):
        fig, (axl, axr) = _two_panels()
        for (w, a, f), c in zip(d["left"], _pick_colours(len(d["left"]))):
            axl.plot(beta, f, color=c, lw=1.5, label=rf"$\varpi={w:g}$")
            axl.plot([TWO_THIRDS], [-w], "o", ms=3.5, color=c)
        axl.set_title(r"$\hat{a}=0$", loc="left")
        for (w, a, f), c in zip(d["right"], _pick_colours(len(d["right"]))):
            axr.plot(beta, f, color=c, lw=1.5, label=rf"$\hat{{a}}={a:g}$")
        axr.set_title(r"$\varpi=1$", loc="left")
        ins = axr.inset_axes((0.40, 0.53, 0.36, 0.36))  # the isotropic state: inflection (â = 0) or minimum
        zoom = (beta >= -0.1) & (beta <= 0.3)
        for (w, a, f), c in zip(d["right"], _pick_colours(len(d["right"]))):
            ins.plot(beta[zoom], f[zoom], color=c, lw=1.2)
        ins.axhline(0.0, color="0.3", lw=0.5)
        ins.set_xlim(-0.1, 0.3)
        ins.set_ylim(-0.03, 0.05)
        ins.tick_params(labelsize=6)
        ins.set_title(r"near $\beta=0$", fontsize=7, pad=2)
        for a in (axl, axr):
            a.set_xlim(*BETA_RANGE)
            a.set_xlabel(r"$\beta$")
            a.set_ylabel(r"$f_{\varpi,\hat{a}}(\beta)$")
            _mark_ordered(a)
            a.legend(frameon=False, loc="lower left")
        out.mkdir(parents=True, exist_ok=True)
        _save_figure(fig, paths)
        plt.close(fig)
    return paths


def figure_ldg_density(out: Path, force: bool = False, n: int = 401) -> list[Path]:
    """Fig. LdGInBetaAndH into ``out/fig_ldg_density.png`` / ``.pdf``: the density of
    eq. LdGReduced__hatH0_equals_0 with κ = 5, H0 = ϖ = 1, L = κ̄ = 0; left over β at fixed H (and κ = 0),
    right over H at fixed β."""
    import matplotlib.pyplot as plt

    out = Path(out)
    paths = [out / "fig_ldg_density.png", out / "fig_ldg_density.pdf"]
    check_outputs(paths, force)
    d = ldg_density_curves(n)
    with plt.rc_context(_paper_style()):
        fig, (axl, axr) = _two_panels()
        for (h, u), c in zip(d["left"], _pick_colours(len(d["left"]))):
            axl.plot(d["beta"], u, color=c, lw=1.5, label=rf"$\mathcal{{H}}={h:g}$")
        axl.plot(d["beta"], d["kappa0"], color="k", lw=1.3, ls="--", label=r"$\kappa=0$")
        axl.set_xlim(*BETA_RANGE)
        axl.set_ylim(-1.6, 3.0)
        axl.set_xlabel(r"$\beta$")
        axl.set_ylabel(r"energy density")
        axl.set_title(r"fixed $\mathcal{H}$ ($\kappa=5$, $\mathcal{H}_0=\varpi=1$)", loc="left")
        _mark_ordered(axl)
        axl.legend(frameon=False, loc="upper left", ncol=2)
        for (b, u), c in zip(d["right"], _pick_colours(len(d["right"]))):
            lab = r"$\beta=\frac{2}{3}$" if b == TWO_THIRDS else rf"$\beta={b:g}$"
            axr.plot(d["H"], u, color=c, lw=1.5, label=lab)
        axr.set_xlim(*H_RANGE)
        axr.set_ylim(-1.6, 3.0)
        axr.axvline(LDG["H0"], color="0.45", lw=0.8, ls=(0, (4, 3)), zorder=0)
        axr.set_xlabel(r"$\mathcal{H}$")
        axr.set_ylabel(r"energy density")
        axr.set_title(r"fixed $\beta$", loc="left")
        axr.legend(frameon=False, loc="upper center", ncol=2)
        out.mkdir(parents=True, exist_ok=True)
        _save_figure(fig, paths)
        plt.close(fig)
    return paths
