"""A run folder: what it holds, whether it may be written, and readers for its files (one policy for all).

``config.toml`` (resolved config), ``energy.csv``, ``timings.csv``, ``summary.json`` (status "running",
"finished", "failed" or "interrupted"), ``checkpoint.npz``, ``paraview/``, ``energy.png``, ``run.log``."""
from __future__ import annotations

import shutil
import sys
import tomllib
from pathlib import Path

from .checkpoint import CHECKPOINT
from .files import read_json

__all__ = ["RunDir", "RunDirError", "summary_fields"]


def summary_fields(summary: dict) -> list[str]:
    """The names of the model's extra fields in a summary.json: every ``<name>`` with the numbers
    ``<name>_min`` and ``<name>_max`` (the writers' statistics of each field; none for a model without)."""
    return [k[:-4] for k, v in summary.items() if k.endswith("_min") and isinstance(v, (int, float))
            and isinstance(summary.get(k[:-4] + "_max"), (int, float))]


class RunDirError(ValueError):
    """The folder cannot be used as asked (one line naming it and what to do)."""


class RunDir:
    def __init__(self, path):
        self.path = Path(path)

    def __repr__(self):
        return f"RunDir({str(self.path)!r})"

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    # ------------------------------------------------------------------ state
    @property
    def is_empty(self) -> bool:
        return not self.path.exists() or (self.path.is_dir() and not any(self.path.iterdir()))

    def summary(self) -> dict:
        """summary.json ({} if absent or unreadable)."""
        return read_json(self.path / "summary.json")

    @property
    def status(self) -> str | None:
        return self.summary().get("status")

    @property
    def finished(self) -> bool:
        return self.status == "finished"

    @property
    def has_checkpoint(self) -> bool:
        return (self.path / CHECKPOINT).is_file()

    def config_dict(self) -> dict:
        """The resolved config.toml as a dict (raises OSError / tomllib.TOMLDecodeError)."""
        return tomllib.loads((self.path / "config.toml").read_text())

    # ------------------------------------------------------------------ policy
    def check_writable(self, force: bool = False, resume: bool = False) -> None:
        """RunDirError unless a new run may be written here (empty, or ``force``) or resumed (``resume``: a
        checkpoint must exist)."""
        if self.path.exists() and not self.path.is_dir():
            raise RunDirError(f"output '{self.path}' exists and is not a directory")
        if resume and force:
            raise RunDirError("--resume and --force exclude each other")
        if resume:
            if not self.has_checkpoint:
                raise RunDirError(f"--resume: no checkpoint in '{self.path}' (expected {self.path / CHECKPOINT})")
            return
        if not self.is_empty and not force:
            raise RunDirError(f"output directory '{self.path}' exists and is not empty (use --force to overwrite, "
                              "--resume to continue)")

    def prepare(self, force: bool = False) -> None:
        """An empty folder for a new run (a non-empty one only with ``force``: its content is deleted)."""
        self.check_writable(force=force)
        if not self.is_empty:
            shutil.rmtree(self.path)
        self.path.mkdir(parents=True, exist_ok=True)

    # ------------------------------------------------------------------ logs
    def log(self, msg: str) -> None:
        """Append a line to ``run.log`` (and stderr): what the run decided on its own (τ halvings)."""
        with open(self.path / "run.log", "a") as fh:
            fh.write(msg + "\n")
        print(f"lipidflow: {msg}", file=sys.stderr)
