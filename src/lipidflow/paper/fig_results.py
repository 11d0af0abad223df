"""Fig. results: the relaxation of the l=5, m=3, A=0.5 perturbed unit sphere for the four models.

Plan (reuse finished runs with the same config), run (in this process, or on a dask LocalCluster of
:mod:`lipidflow.sweep.cluster` for ``jobs`` > 1; each run is :func:`lipidflow.api.prepare_run` with a
:class:`~lipidflow.paper.snapshots.SnapshotRecorder`), draw ``fig_results.png`` / ``.pdf``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..api import prepare_run
from ..config import ConfigError, RunConfig, parse_config
from ..io.csvlog import read_csv_columns
from ..io.plot import agg, save_figure
from ..io.rundir import RunDir
from ..loop import IterationInterval, RunFailed
from .cases import (PAPER_EQUILIBRIUM_U_H, PAPER_INITIAL_U_H, RESULTS_RUNS, SNAPSHOT_LEVELS, ResultsRun, n_steps,
                    results_configs, time_label)
from .render import PAPER_STYLE, beta_colormap, check_outputs, plain_log_ticks, render_surface
from .snapshots import SnapshotRecorder, load_snapshots

__all__ = ["run_state", "ResultsPlan", "plan_results", "run_one", "run_results", "draw_results", "figure_results"]

ENERGY_KEYS = ("t", "U_H", "beta_min", "beta_max")


# ----------------------------------------------------------------------------------------------------------
# planning, reusing
# ----------------------------------------------------------------------------------------------------------
def _comparable(cfg: RunConfig) -> dict:
    return cfg.model_dump(exclude={"meta", "output"})


def run_state(folder: Path, cfg: RunConfig) -> tuple[str, str]:
    """("new" | "reuse" | "conflict", reason) for the run folder of ``cfg``."""
    rundir = RunDir(folder)
    if rundir.is_empty:
        return "new", ""
    if not rundir.path.is_dir():
        return "conflict", "exists and is not a directory"
    summary = rundir.summary()
    try:
        stored = parse_config(rundir.config_dict(), str(rundir / "config.toml"))
    except (OSError, ValueError):  # ConfigError and TOMLDecodeError are ValueErrors
        stored = None
    if not summary or stored is None:
        return "conflict", "holds no readable summary.json/config.toml"
    if summary.get("status") != "finished":
        return "conflict", f"holds an unfinished run (status {summary.get('status')!r})"
    if _comparable(stored) != _comparable(cfg):
        return "conflict", "holds a finished run with a different config"
    if not (rundir / "snapshots.npz").is_file():
        return "conflict", "holds a finished run without snapshots.npz"
    return "reuse", ""


@dataclass
class ResultsPlan:
    out: Path
    configs: dict[str, RunConfig]
    states: dict[str, str]

    def folder(self, name: str) -> Path:
        return self.out / name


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


# ----------------------------------------------------------------------------------------------------------
# running
# ----------------------------------------------------------------------------------------------------------
def run_one(name: str, cfg_data: dict, folder: str, threads: int = 0) -> dict:
    """One run of Fig. results in this process into ``folder`` (emptied first), with ``snapshots.npz``; returns
    its summary. Raises RunFailed / KeyboardInterrupt. Also the dask task (``threads``: NGSolve threads)."""
    if threads:
        import ngsolve as ngs

        ngs.SetNumThreads(threads)
    cfg = parse_config(cfg_data, f"figure results ({name})")
    folder = Path(folder)
    sim = prepare_run(cfg, folder, force=True,
                      callbacks=[(SnapshotRecorder(folder / "snapshots.npz"), IterationInterval(1))])
    sim.run()
    return RunDir(folder).summary()


def _status_line(folder: Path) -> str:
    s = RunDir(folder).summary()
    try:
        return f"t={s['t']:.3g} U_H={s['U_H']:.4g}"
    except (KeyError, TypeError, ValueError):
        return "starting"


def _collect(name: str, result: Callable[[], dict], echo, summaries: dict, failures: list) -> None:
    """The summary of run ``name`` from ``result()`` into ``summaries`` (echoed), or its RunFailed into
    ``failures``."""
    try:
        summaries[name] = s = result()
    except RunFailed as exc:
        failures.append(f"{name}: {exc}")
        return
    echo(f"{name}: finished in {s['wall_time_s']:.0f} s, U_H={s['U_H']:.4g}")


def _run_on_cluster(plan: ResultsPlan, todo: list[str], jobs: int, echo, summaries: dict, failures: list,
                    poll_s: float) -> None:
    """The runs ``todo`` on a LocalCluster of ``jobs`` worker processes, longest first."""
    from ..sweep.cluster import local_client
    from ..sweep.runner import wait_each
    from ..sweep.task import RESOURCE

    # longest first (BE/LH steps cost ~1.5 NSH steps): two workers then finish together
    todo = sorted(todo, key=lambda nm: -n_steps(plan.configs[nm]) * (1.5 if plan.configs[nm].model.name != "nsh"
                                                                     else 1.0))

    def done(f, name: str) -> None:
        if f.status == "lost":
            failures.append(f"{name}: the task's result was lost")
        else:
            _collect(name, f.result, echo, summaries, failures)

    def idle(rest: dict) -> None:
        echo("  " + "; ".join(f"{name}: {_status_line(plan.folder(name))}" for name in rest.values()))

    with local_client(jobs, len(todo), memory_limit=0) as (client, threads):
        pending = {}
        try:
            for name in todo:
                f = client.submit(run_one, name, plan.configs[name].model_dump(), str(plan.folder(name)), threads,
                                  resources={RESOURCE: 1}, pure=False)
                pending[f] = name
                echo(f"{name}: queued ({time_label(plan.configs[name])})")
            wait_each(pending, done, idle, idle_s=poll_s)
        except KeyboardInterrupt:
            for f in pending:
                f.cancel()
            raise


def run_results(plan: ResultsPlan, jobs: int = 2, echo: Callable[[str], None] | None = None,
                poll_s: float = 30.0) -> dict[str, dict]:
    """Run the runs the plan needs (``jobs`` at a time on a LocalCluster; ``jobs`` = 1: in this process), with a
    status line every ``poll_s`` seconds in which none finished.

    Returns name → summary for all four. Raises RunFailed naming the model(s) after the others have finished.
    """
    echo = echo or (lambda _msg: None)
    plan.out.mkdir(parents=True, exist_ok=True)
    summaries, todo = {}, []
    for name, state in plan.states.items():
        if state == "reuse":
            summaries[name] = RunDir(plan.folder(name)).summary()
            echo(f"{name}: reusing the finished run in {plan.folder(name)}")
        else:
            todo.append(name)
    failures = []
    if todo and jobs <= 1:
        for name in todo:
            echo(f"{name}: running ({time_label(plan.configs[name])})")
            _collect(name, lambda: run_one(name, plan.configs[name].model_dump(), str(plan.folder(name))), echo,
                     summaries, failures)
    elif todo:
        _run_on_cluster(plan, todo, jobs, echo, summaries, failures, poll_s)
    if failures:
        raise RunFailed("; ".join(failures))
    return {name: summaries[name] for name in plan.configs}


# ----------------------------------------------------------------------------------------------------------
# drawing
# ----------------------------------------------------------------------------------------------------------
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
    from matplotlib.cm import ScalarMappable

    plt = agg()
    out = Path(out)
    paths = [out / "fig_results.png", out / "fig_results.pdf"] if paths is None else [Path(p) for p in paths]
    data = {r.name: (read_csv_columns(out / r.name / "energy.csv", ENERGY_KEYS),
                     load_snapshots(out / r.name / "snapshots.npz")) for r in runs}
    extent = 1.02 * max(float(np.abs(s["tris"]).max()) for _, snaps in data.values() for s in snaps.values())
    with plt.rc_context(PAPER_STYLE):
        ncol, nrow = len(COLUMNS), len(runs)
        fig = plt.figure(figsize=(12.0, 6.2))
        outer = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.45], wspace=0.10, left=0.06, right=0.995,
                                 bottom=0.085, top=0.91)
        ax = fig.add_subplot(outer[0])
        right = outer[1].subgridspec(nrow + 1, ncol, height_ratios=[1] * nrow + [0.07], hspace=0.30, wspace=0.04)
        for r in runs:
            e, snaps = data[r.name]
            ok = (e["t"] > 0) & (e["U_H"] > 0)
            ax.loglog(e["t"][ok], e["U_H"][ok], color=r.colour, lw=1.6, label=r.label)
            ts = [(s["t"], s["U_H"]) for k, s in snaps.items() if s["t"] > 0 and k != "final"]
            if ts:
                ax.plot(*zip(*ts), "o", ms=4.5, mfc="white", mec=r.colour, mew=1.3, zorder=5)
        for lv in (*SNAPSHOT_LEVELS, PAPER_EQUILIBRIUM_U_H):
            ax.axhline(lv, color="0.55", lw=0.6, ls=(0, (3, 3)), zorder=0)
        plain_log_ticks(ax, (4, PAPER_EQUILIBRIUM_U_H, 6, 7, 8, 10, 11.5, 14, 17, 20, 25))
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
        save_figure(fig, paths)
        plt.close(fig)
    return paths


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
             f"{time_label(configs['be'])}, "
             rf"$\Phi$ = {configs['be'].model.immobility}")
    draw_results(out, paths=paths, title=title)
    return {"figure": paths, "runs": summaries, "plan": plan.states, "wall_time_s": time.perf_counter() - t0}
