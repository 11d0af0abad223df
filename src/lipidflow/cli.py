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
    """Validate a config (and its mesh file) without running."""
    from .api import check_config
    from .config import ConfigError, load_config

    try:
        cfg = load_config(config, set_ or [])
        check_config(cfg)
    except (ConfigError, ImportError) as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    typer.echo(f"{config}: ok (model {cfg.model.name}, surface {cfg.surface.shape}, dt {cfg.time.dt}, "
               f"t_end {cfg.time.t_end})")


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
        beta = f", beta in [{s['beta_min']:.4f}, {s['beta_max']:.4f}]" if "beta_min" in s else ""
        typer.echo(f"{name}: {res['plan'][name]}, t={s['t']:.4g}, U_H={s['U_H']:.5g}, "
                   f"R_eq={s['radius_equivalent']:.5f}{beta}")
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
