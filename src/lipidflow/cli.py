"""Command line: ``lipidflow run|check`` (thin: parses and calls library functions).

Exit codes: 0 success, 2 bad input (config, mesh file, output folder), 3 numerical failure during a run,
130 interrupted (Ctrl-C).
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from . import __version__

__all__ = ["app", "main"]

EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_INTERRUPTED = 2, 3, 130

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
        quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False) -> None:
    """Run a simulation; writes config.toml, energy.csv, energy.png, paraview/fields.pvd, summary.json."""
    from .config import ConfigError, load_config
    from .simulation import RunFailed, Simulation, prepare_output

    try:
        cfg = load_config(config, set_ or [])
        out = out or Path("runs") / config.stem
        if out.exists() and any(out.iterdir()) and not force:  # fail before any expensive set-up
            raise ConfigError(f"output directory '{out}' exists and is not empty (use --force to overwrite)")
        sim = Simulation(cfg, out, progress=not quiet and sys.stderr.isatty())
        prepare_output(out, force)
    except ConfigError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    import signal

    def _terminate(signum, frame):  # SIGTERM (e.g. a batch scheduler) ends the run like Ctrl-C
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _terminate)
    try:
        summary = sim.run()
    except RunFailed as exc:
        _fail(f"run failed: {exc} (outputs so far kept in '{out}')", EXIT_RUN_FAILED)
    except KeyboardInterrupt:
        _fail(f"interrupted; outputs so far kept in '{out}'", EXIT_INTERRUPTED)
    typer.echo(f"finished: {summary['steps']} steps to t={summary['t']:.6g} in {summary['wall_time_s']:.1f} s; "
               f"U_H={summary['U_H']:.5g}, area drift {summary['area_drift']:.2e}, "
               f"R_eq={summary['radius_equivalent']:.5f}  -> {out}")


@app.command()
def check(config: ConfigArg, set_: SetOpt = None) -> None:
    """Validate a config (and its mesh file) without running."""
    from .config import ConfigError, load_config

    try:
        cfg = load_config(config, set_ or [])
        if cfg.surface.shape == "file":
            from .geometry.meshfile import SurfaceFileError, read_triangulation

            try:
                read_triangulation(cfg.surface.path)
            except SurfaceFileError as exc:
                raise ConfigError(f"surface.path: {exc}") from None
    except ConfigError as exc:
        _fail(str(exc), EXIT_BAD_INPUT)
    typer.echo(f"{config}: ok (model {cfg.model.name}, surface {cfg.surface.shape}, dt {cfg.time.dt}, "
               f"t_end {cfg.time.t_end})")


@app.command(name="list-models")
def list_models() -> None:
    """List the registered models."""
    from .models import MODELS

    for name, cls in MODELS.items():
        typer.echo(f"{name}: {(cls.__doc__ or '').splitlines()[0]}")


@app.callback(invoke_without_command=True)
def _version(version: Annotated[bool, typer.Option("--version", help="print the version")] = False) -> None:
    if version:
        typer.echo(__version__)
        raise typer.Exit(0)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
