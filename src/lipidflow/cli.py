"""Command line: ``lipidflow run|check`` (thin: parses and calls library functions).

Exit codes: 0 success, 2 bad input (config, mesh file, output folder), 3 numerical failure during a run,
130 interrupted (Ctrl-C).
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._version import __version__
from .exit_codes import BAD_INPUT as EXIT_BAD_INPUT
from .exit_codes import INTERRUPTED as EXIT_INTERRUPTED
from .exit_codes import RUN_FAILED as EXIT_RUN_FAILED

__all__ = ["app", "main"]

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="lipidflow: hydrodynamic surface models of lipid bilayers on evolving surfaces.")


def _fail(msg: str, code: int) -> None:
    typer.echo(f"lipidflow: error: {msg}", err=True)
    raise typer.Exit(code)


ConfigArg = Annotated[Path, typer.Argument(help="TOML config file", show_default=False)]
SetOpt = Annotated[Optional[list[str]], typer.Option("--set", help="override a key: --set time.dt=5e-3 (repeatable)")]


@app.command()
def run(config: ConfigArg,
        out: Annotated[Optional[Path], typer.Option(help="output folder (default: runs/<config name>)")] = None,
        set_: SetOpt = None,
        force: Annotated[bool, typer.Option("--force", help="overwrite a non-empty output folder")] = False,
        resume: Annotated[bool, typer.Option("--resume", help="continue from the checkpoint in the output folder")] = False,
        quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False) -> None:
    """Run a simulation; writes config.toml, energy.csv, energy.png, paraview/fields.pvd, summary.json and
    checkpoint.npz. SIGINT/SIGTERM finish the current step, checkpoint and exit 130; --resume continues."""
    from .api import Run, prepare_run
    from .config import ConfigError, load_config
    from .loop import RunFailed

    try:
        cfg = load_config(config, set_ or [])
        out = out or Path("runs") / config.stem
        sim = prepare_run(cfg, out, force=force, resume=resume, progress=not quiet and sys.stderr.isatty())
    except (ConfigError, ImportError) as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    try:
        sim.run()
    except RunFailed as exc:
        _fail(f"run failed: {exc} (outputs so far kept in '{out}')", EXIT_RUN_FAILED)
    except KeyboardInterrupt:
        _fail(f"interrupted ({sim.message}); outputs and checkpoint kept in '{out}'", EXIT_INTERRUPTED)
    summary = Run(out).summary
    typer.echo(f"finished: {summary['steps']} steps to t={summary['t']:.6g} in {summary['wall_time_s']:.1f} s; "
               f"U_H={summary['U_H']:.5g}, area drift {summary['area_drift']:.2e}, "
               f"R_eq={summary['radius_equivalent']:.5f}  -> {out}")


@app.command()
def check(config: ConfigArg, set_: SetOpt = None) -> None:
    """Validate a config without running: the schema, then this machine's memory for the mesh size (and a mesh
    file's triangulation). Prints one line: ok with the size estimate (exit 0), or the refusal (exit 2)."""
    from .api import check_config
    from .config import ConfigError, load_config

    try:
        cfg = load_config(config, set_ or [])
        notes = check_config(cfg)
    except (ConfigError, ImportError) as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    typer.echo(f"{config}: ok (model {cfg.model.name}, surface {cfg.surface.shape}, dt {cfg.time.dt}, "
               f"t_end {cfg.time.t_end}; {'; '.join(notes)})")


def _open_runs(paths: list[Path]):
    """The runs of ``paths`` (each a run folder with config.toml and energy.csv), or a one-line exit 2."""
    from .api import Run

    runs = []
    for p in paths:
        if not p.is_dir():
            _fail(f"run folder '{p}' does not exist", EXIT_BAD_INPUT)
        if not (p / "config.toml").is_file() or not (p / "energy.csv").is_file():
            _fail(f"'{p}' is not a run folder (no config.toml / energy.csv)", EXIT_BAD_INPUT)
        runs.append(Run(p))
    return runs


#: the final values ``info`` prints (those present in summary.json); the fields' statistics follow the radius
INFO_KEYS = ("U_H", "E_total", "area", "area_drift", "volume", "reduced_volume", "volume_drift", "pressure_jump",
             "radius_equivalent", "min_angle_deg", "max_speed", "max_energy_increase", "dt_final")


def _info_keys(summary: dict) -> list[str]:
    from .io.rundir import summary_fields

    i = INFO_KEYS.index("radius_equivalent") + 1
    stats = [f"{n}_{s}" for n in summary_fields(summary) for s in ("min", "mean", "max")]
    return [*INFO_KEYS[:i], *stats, *INFO_KEYS[i:]]


@app.command()
def info(run_dir: Annotated[Path, typer.Argument(help="run folder", show_default=False)]) -> None:
    """Status, steps, time, wall time, the config's differences from the defaults and the final values of a run."""
    from .config import RunConfig, model_config_class

    (r,) = _open_runs([run_dir])
    s = r.summary
    try:
        cfg = r.config
    except Exception as exc:  # noqa: BLE001 - a broken config.toml is bad input
        _fail(f"'{run_dir / 'config.toml'}': {exc}", EXIT_BAD_INPUT)
    mine = cfg.model_dump(exclude_none=True)
    base = RunConfig(model=model_config_class(cfg.model.name)()).model_dump(exclude_none=True)
    diff = [f"{sec}.{k} = {v!r}" for sec, tab in mine.items() if sec != "meta" and isinstance(tab, dict)
            for k, v in tab.items() if base.get(sec, {}).get(k) != v]
    typer.echo(f"{run_dir}: {s.get('status', 'unknown')}, model {cfg.model.name}, {s.get('steps', '?')} steps to "
               f"t = {s.get('t', float('nan')):.6g} in {s.get('wall_time_s', float('nan')):.1f} s, "
               f"{s.get('ndofs', '?')} DOFs")
    if s.get("message"):
        typer.echo(f"  message: {s['message']}")
    typer.echo("  config (differences from the defaults):" + ("" if diff else " none"))
    for line in diff:
        typer.echo(f"    {line}")
    typer.echo("  final values:")
    for k in _info_keys(s):
        if isinstance(s.get(k), (int, float)):
            typer.echo(f"    {k} = {s[k]:.6g}")


@app.command()
def plot(runs: Annotated[list[Path], typer.Argument(help="run folders", show_default=False)],
         out: Annotated[Path, typer.Option(help="figure file (.png, .pdf or .svg)")],
         y: Annotated[Optional[list[str]], typer.Option(help="energy.csv column(s) against t (repeatable; default "
                                                          "U_H)")] = None,
         logx: Annotated[bool, typer.Option("--logx", help="logarithmic t axis")] = False,
         logy: Annotated[bool, typer.Option("--logy", help="logarithmic y axis")] = False,
         force: Annotated[bool, typer.Option("--force", help="overwrite an existing figure")] = False) -> None:
    """Overlay energy.csv columns of several runs against t (e.g. the members of a sweep)."""
    from .io.plot import agg, save_figure

    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        _fail(f"--out '{out}': the figure must be .png, .pdf or .svg", EXIT_BAD_INPUT)
    if out.exists() and not force:
        _fail(f"--out '{out}' exists (use --force to overwrite)", EXIT_BAD_INPUT)
    if not out.parent.is_dir():
        _fail(f"--out '{out}': folder '{out.parent}' does not exist", EXIT_BAD_INPUT)
    cols = y or ["U_H"]
    frames = []
    for r in _open_runs(runs):
        e = r.energy
        missing = [c for c in cols if c not in e.columns]
        if missing:
            _fail(f"run '{r.path}': energy.csv has no column {missing[0]!r} (columns: {', '.join(e.columns)})",
                  EXIT_BAD_INPUT)
        frames.append((r.path.name or str(r.path), e))
    plt = agg()
    fig, axes = plt.subplots(len(cols), 1, figsize=(6.4, 3.2 * len(cols)), dpi=120, squeeze=False)
    for ax, c in zip(axes[:, 0], cols):
        for name, e in frames:
            t, v = e["t"].to_numpy(), e[c].to_numpy()
            keep = (t > 0) if logx else slice(None)
            ax.plot(t[keep], v[keep], label=name)
        ax.set_xscale("log" if logx else "linear")
        ax.set_yscale("log" if logy else "linear")
        ax.set_ylabel(c)
        ax.grid(True, which="both", alpha=0.3)
    axes[-1, 0].set_xlabel("t")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, [out])
    plt.close(fig)
    typer.echo(f"{out}: {', '.join(cols)} of {len(frames)} run(s)")


@app.command(name="list-models")
def list_models() -> None:
    """List the registered models (built-ins, installed plugins, modules in $LIPIDFLOW_MODELS) and their
    parameters."""
    from .models import param_specs, registry

    try:
        models = registry()
    except ImportError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    for name, cls in sorted(models.items()):
        typer.echo(f"{name}: {(cls.__doc__ or '').splitlines()[0]}")
        for s in param_specs(cls.Params):
            bounds = " ".join(f"{k} {v:g}" for k, v in s.bounds.items())
            choices = f" one of {', '.join(s.choices)}" if s.choices else ""
            typer.echo(f"    {s.name} ({s.symbol}) = {s.default!r}{choices}{' [' + bounds + ']' if bounds else ''}: "
                       f"{s.doc}")


@app.callback(invoke_without_command=True)
def _version(version: Annotated[bool, typer.Option("--version", help="print the version")] = False) -> None:
    if version:
        typer.echo(__version__)
        raise typer.Exit(0)


# ---------------------------------------------------------------------------------------- lipidflow figure
figure_app = typer.Typer(no_args_is_help=True,
                         help="Reproduce the paper's figures headless: results, double-well, ldg-density.")
app.add_typer(figure_app, name="figure")

FigOutOpt = Annotated[Path, typer.Option(help="output folder")]
FigForceOpt = Annotated[bool, typer.Option("--force", help="overwrite existing figure files")]


@figure_app.command("results")
def figure_results_cmd(
        preset: Annotated[str, typer.Option(help="demo (maxh 0.3, adaptive BDF2) | accurate (maxh 0.17: crossing "
                                                 "times within 1 % of converged) | paper (maxh 0.1, adaptive BDF2, "
                                                 "t_end 10: hours) | demo-euler (maxh 0.3, the paper's Euler, "
                                                 "dt 1e-2)")] = "demo",
        out: Annotated[Optional[Path], typer.Option(help="folder of the four runs and the figure "
                                                         "(default: runs/fig_results_<preset>)")] = None,
        maxh: Annotated[Optional[float], typer.Option(help="mesh size instead of the preset's")] = None,
        dt: Annotated[Optional[float], typer.Option(help="time step (adaptive: the first) instead of the preset's")] = None,
        t_end: Annotated[Optional[float], typer.Option("--t-end", help="end time of all four runs instead of the "
                                                                       "preset's")] = None,
        set_: SetOpt = None,
        jobs: Annotated[int, typer.Option(min=1, help="runs at a time, each in its own process")] = 2,
        force: Annotated[bool, typer.Option("--force", help="overwrite the figure; rerun run folders holding an "
                                                            "unfinished run or one with another config")] = False,
        quiet: Annotated[bool, typer.Option("--quiet", help="no progress lines")] = False) -> None:
    """Fig. results: run (or reuse) BE, NSH H0=0, LH, NSH H0=-1.77 on the perturbed sphere; draw fig_results.png/.pdf.

    Snapshots at the first steps where U_H falls to 17, 11.5, 10 (to the nearest step), initial and final.
    """
    from .config import ConfigError
    from .io.rundir import summary_fields
    from .loop import RunFailed
    from .paper import figure_results

    out = out or Path("runs") / f"fig_results_{preset}"
    echo = (lambda _m: None) if quiet else (lambda m: typer.echo(m, err=True))
    try:
        res = figure_results(out, preset, force=force, jobs=jobs, maxh=maxh, dt=dt, t_end=t_end,
                             overrides=set_ or [], echo=echo)
    except ConfigError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    except RunFailed as exc:
        _fail(f"run failed: {exc} (outputs so far kept in '{out}')", EXIT_RUN_FAILED)
    except KeyboardInterrupt:
        _fail(f"interrupted; outputs so far kept in '{out}'", EXIT_INTERRUPTED)
    for name, s in res["runs"].items():
        ranges = "".join(f", {n} in [{s[n + '_min']:.4f}, {s[n + '_max']:.4f}]" for n in summary_fields(s))
        typer.echo(f"{name}: {res['plan'][name]}, t={s['t']:.4g}, U_H={s['U_H']:.5g}, "
                   f"R_eq={s['radius_equivalent']:.5f}{ranges}")
    typer.echo(f"figure: {res['figure'][0]} (+ .pdf) in {res['wall_time_s']:.0f} s")


def _draw_figure(name: str, out: Path, force: bool) -> None:
    """Run ``paper.<name>(out, force=…)``; a ConfigError (existing file without --force, bad --out) exits 2."""
    from . import paper
    from .config import ConfigError

    try:
        paths = getattr(paper, name)(out, force=force)
    except ConfigError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    typer.echo(f"figure: {paths[0]} (+ .pdf)")


@figure_app.command("double-well")
def figure_double_well_cmd(out: FigOutOpt = Path("runs/figures"), force: FigForceOpt = False) -> None:
    """Fig. DW: the double-well potential f(beta) of eq. DW; writes fig_double_well.png/.pdf."""
    _draw_figure("figure_double_well", out, force)


@figure_app.command("ldg-density")
def figure_ldg_density_cmd(out: FigOutOpt = Path("runs/figures"), force: FigForceOpt = False) -> None:
    """Fig. LdGInBetaAndH: the energy density of eq. LdGReduced__hatH0_equals_0; writes fig_ldg_density.png/.pdf."""
    _draw_figure("figure_ldg_density", out, force)


@app.command()
def sweep(sweep_file: Annotated[Path, typer.Argument(help="sweep TOML file: base = \"case.toml\" and a \\[sweep] "
                                                           "table of lists under quoted dotted keys",
                                                      show_default=False)],
          out: Annotated[Optional[Path], typer.Option(help="output folder (default: runs/<sweep name>)")] = None,
          workers: Annotated[Optional[int], typer.Option(help="LocalCluster worker processes, one run each "
                                                              "(default: fitted to the machine)")] = None,
          scheduler: Annotated[Optional[str], typer.Option(help="address of an existing dask scheduler")] = None,
          force: Annotated[bool, typer.Option("--force", help="delete a non-empty output folder and start over")
                           ] = False,
          retry_failed: Annotated[bool, typer.Option("--retry-failed", help="rerun failed runs from scratch")
                                  ] = False) -> None:
    """Run a parameter sweep (Cartesian product) on dask.distributed; writes one folder per run and sweep.csv.

    The same sweep into the same --out again resumes it (finished runs skipped, interrupted ones continued).

    Exit 0 if all runs finished, 3 if any failed, 2 for bad input (nothing written), 130 interrupted.
    """
    from .config import ConfigError
    from .sweep import load_sweep, run_sweep

    try:
        spec = load_sweep(sweep_file)
        out = out or Path("runs") / sweep_file.stem
        code = run_sweep(spec, out, workers=workers, scheduler=scheduler, force=force, retry_failed=retry_failed)
    except ConfigError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    if code in (0, EXIT_RUN_FAILED):
        typer.echo(f"sweep {'finished' if code == 0 else 'done with failures'}: see {out / 'sweep.csv'}")
    raise typer.Exit(code)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
