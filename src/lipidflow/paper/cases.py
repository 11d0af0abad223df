"""The runs of Fig. results: the four models, their colours, the presets (resolution) and their configs."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

from ..config import ConfigError, RunConfig, apply_overrides, parse_config
from ..models.base import TWO_THIRDS

__all__ = ["RESULTS_RUNS", "PRESETS", "PUBLIC_PRESETS", "Preset", "ResultsRun", "results_configs", "n_steps",
           "time_label", "ADAPTIVE_BDF2",
           "SNAPSHOT_LEVELS", "PAPER_INITIAL_U_H", "PAPER_EQUILIBRIUM_U_H", "BLUE", "APRICOT", "GREEN", "RED"]

BLUE, APRICOT, GREEN, RED = "#1F5FAD", "#E8956B", "#2E9A48", "#C8252C"

#: U_H levels of the snapshots after the initial one (caption: 19.96 = initial, 17, 11.5, 10, 5.03 = equilibrium)
SNAPSHOT_LEVELS = (17.0, 11.5, 10.0)
PAPER_INITIAL_U_H, PAPER_EQUILIBRIUM_U_H = 19.96, 5.03

FLUID = {"immobility": "jaumann", "rho": 1.0, "upsilon": 1.0, "xi": 0.0, "M": 1.0}  # Φ: docs/numerics.md §12 default


@dataclass(frozen=True)
class ResultsRun:
    """One curve of Fig. results: folder name, legend label, colour, the ``[model]`` table and the initial values of
    the model's fields (``[initial]``, besides V⁰ = 0)."""

    name: str
    label: str
    colour: str
    model: dict
    fields: dict = field(default_factory=dict)


RESULTS_RUNS: tuple[ResultsRun, ...] = (
    ResultsRun("be", "Beris–Edwards", BLUE, {"name": "be", "L": 0.1, "a": 0.0, "b": -27.0, "c": 13.5},
               {"beta": TWO_THIRDS}),
    ResultsRun("nsh_sym", r"Navier–Stokes–Helfrich, $H_0=0$", APRICOT, {"name": "nsh", "kappa": 0.2, "H0": 0.0}),
    ResultsRun("lh", "Landau–Helfrich", GREEN,
               {"name": "lh", "L": 0.1, "kappa": 0.2, "kappa_bar": 0.2, "H0": -1.77, "H0_hat": 0.0,
                "varpi": 1.0, "a_hat": 0.0}, {"beta": TWO_THIRDS}),
    ResultsRun("nsh_asym", r"Navier–Stokes–Helfrich, $H_0=-1.77$", RED, {"name": "nsh", "kappa": 0.2, "H0": -1.77}),
)


@dataclass(frozen=True)
class Preset:
    """Resolution of the Fig. results runs: mesh size, time step (the first one if adaptive), end time per run,
    ParaView cadence and further ``[time]`` keys (scheme, adaptive, tol, dt_max)."""

    maxh: float
    dt: float
    t_end: dict
    vtk_every: int = 0
    description: str = ""
    time: dict = field(default_factory=dict)
    tables: dict = field(default_factory=dict)   # further tables, e.g. {"mesh": {"motion": "bgn"}}


#: The time stepping of the presets, chosen from validation/time_accuracy_adaptive.md (maxh 0.2, t ≤ 1): tol 1e-3
#: puts U_H(0.1 … 1) within 0.35–0.73 % and t(17), t(11.5), t(10) within 0.12–0.29 % of the τ → 0 limit (the four
#: models); tol 3e-4 all within 0.18 %
ADAPTIVE_BDF2 = {"scheme": "bdf2", "adaptive": True, "tol": 1e-3, "dt_max": 0.05}
#: the paper's time stepping: backward Euler at a fixed τ, BGN mesh motion, the area restored in every step
PAPER_SCHEME = {"time": {"scheme": "euler", "adaptive": False}, "mesh": {"motion": "bgn"},
                "constraints": {"area_relaxation_time": 0.0}}


PRESETS: dict[str, Preset] = {
    # at maxh 0.3 all four are within 0.5 % of their equilibrium U_H by t = 2 (BE, LH overshoot to ~5.2 and
    # come back by t ~ 1.5); t_end = 3 leaves a margin
    "demo": Preset(0.3, 1e-3, {r.name: 3.0 for r in RESULTS_RUNS}, vtk_every=10,
                   description="maxh 0.3, adaptive BDF2 (about 4.5k DOFs; a few minutes on 2 cores)",
                   time=ADAPTIVE_BDF2),
    # the coarsest mesh whose times to U_H = 17, 11.5, 10 are within 1 % of the h, τ → 0 limit
    # (validation/time_accuracy_space.md: maxh 0.2 is 0.9–1.5 % off, 0.15 0.3–0.7 %; this preset measured 0.4–1.1 %)
    "accurate": Preset(0.17, 1e-3, {r.name: 3.0 for r in RESULTS_RUNS}, vtk_every=10,
                       description="maxh 0.17, adaptive BDF2: crossing times within 1 % of converged",
                       time=ADAPTIVE_BDF2),
    "paper": Preset(0.1, 1e-3, {r.name: 10.0 for r in RESULTS_RUNS}, vtk_every=20,
                    description="maxh 0.1, adaptive BDF2, t_end 10 (about 40k DOFs)",
                    time={**ADAPTIVE_BDF2, "tol": 3e-4}),
    # the paper's own time stepping (backward Euler, constant τ, BGN mesh motion), at the demo resolution
    "demo-euler": Preset(0.3, 1e-2, {r.name: 3.0 for r in RESULTS_RUNS}, vtk_every=50,
                         description="maxh 0.3, Euler dt 1e-2 (the paper's scheme)", time=PAPER_SCHEME["time"],
                         tables={k: v for k, v in PAPER_SCHEME.items() if k != "time"}),
    # hidden: the CI check of the command (seconds)
    "tiny": Preset(0.45, 1e-2, {r.name: 0.05 for r in RESULTS_RUNS}, vtk_every=0, description="test only",
                   time={**ADAPTIVE_BDF2, "dt_max": 0.02}),
}
PUBLIC_PRESETS = ("demo", "accurate", "paper", "demo-euler")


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
            "initial": {"velocity": [0.0, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 0.0], **run.fields},
            "time": {"dt": float(p.dt if dt is None else dt),
                     "t_end": float(p.t_end[run.name] if t_end is None else t_end), **p.time},
            "output": {"csv_every": 1, "vtk_every": p.vtk_every, "plot": True},
            **p.tables,
        }
        source = f"figure results ({run.name})"
        out[run.name] = parse_config(apply_overrides(data, list(overrides), source), source)
    return out


def n_steps(cfg: RunConfig) -> int:
    """Steps of a run at its initial τ (a cost ranking only; adaptive runs: t_end/dt_max, the fewest)."""
    dt = cfg.time.dt_max if cfg.time.adaptive else cfg.time.dt
    return int(math.ceil(cfg.time.t_end / dt - 1e-9))


def time_label(cfg: RunConfig) -> str:
    """How τ is chosen: "τ = 0.01 (euler)" or "adaptive bdf2, tol 1e-4"."""
    tc = cfg.time
    return f"adaptive {tc.scheme}, tol {tc.tol:g}" if tc.adaptive else f"τ = {tc.dt:g} ({tc.scheme})"
