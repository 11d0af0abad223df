"""The files of a sweep folder: ``sweep.csv`` (one row per run, rewritten atomically) and ``sweep.json``."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from ..config import ConfigError
from ..io.files import atomic_write_text, read_json
from ..io.rundir import summary_fields
from .spec import SweepSpec, normalise, toml_value
from .task import one_line

__all__ = ["SweepTable", "check_output", "previous_rows", "write_manifest", "SUMMARY_KEYS", "CSV_NAME",
           "MANIFEST_NAME"]

#: the summary values of every run in sweep.csv; then the mean of each of the model's fields (``<field>_mean``)
SUMMARY_KEYS = ("t", "steps", "wall_time_s", "ndofs", "U_H", "E_total", "area", "volume", "reduced_volume",
                "pressure_jump", "radius_equivalent")
CSV_NAME, MANIFEST_NAME = "sweep.csv", "sweep.json"


def check_output(out: Path, spec: SweepSpec, force: bool) -> bool:
    """Whether ``out`` holds a previous run of this sweep (resume); raise ConfigError if it may not be used."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output '{out}' exists and is not a directory")
    if not out.exists() or not any(out.iterdir()):
        return False
    if force:
        o = out.resolve()
        for f in (spec.path.resolve(), spec.base):
            if f.is_relative_to(o):
                raise ConfigError(f"--force would delete '{out}', which contains '{f}'; choose another --out")
        return False
    manifest = read_json(out / MANIFEST_NAME)
    try:
        same = ((out / CSV_NAME).is_file() and set(manifest["keys"]) == set(spec.keys)
                and normalise(manifest["base_config"]) == spec.base_config)
    except (ValueError, KeyError, TypeError):
        same = False
    if not same:
        what = ("holds a sweep with another base config or other swept keys" if (out / CSV_NAME).is_file()
                else "exists and is not empty and holds no sweep.csv of this sweep")
        raise ConfigError(f"output directory '{out}' {what} (use --force to overwrite, or another --out)")
    return True


def write_manifest(out: Path, spec: SweepSpec) -> None:
    atomic_write_text(Path(out) / MANIFEST_NAME, json.dumps(spec.manifest(), indent=2) + "\n")


def previous_rows(out: Path) -> dict[str, dict]:
    """The rows of an earlier ``sweep.csv`` by run folder ({} if there is none)."""
    try:
        with open(Path(out) / CSV_NAME, newline="") as fh:
            return {r["run_dir"]: r for r in csv.DictReader(fh)}
    except (OSError, KeyError, csv.Error):
        return {}


def _csv_value(v: Any) -> str:
    return v if isinstance(v, str) else toml_value(v)


class SweepTable:
    """The rows of sweep.csv (parameters, run folder, status, reason, summary values), rewritten atomically
    by ``write``."""

    def __init__(self, out: Path, spec: SweepSpec):
        self.out, self.spec = Path(out), spec
        self.rows: dict[str, dict] = {}
        for r in spec.runs:
            self.rows[r.name] = {**{k: _csv_value(v) for k, v in r.params.items()}, "run_dir": r.name,
                                 "status": "pending", "reason": ""}

    def set(self, name: str, status: str, reason: str = "", summary: dict | None = None) -> None:
        row = self.rows[name]
        row["status"], row["reason"] = status, one_line(reason) if reason else ""
        summary = summary or {}
        means = [k for k in row if self._field_mean(k)] + [f"{n}_mean" for n in summary_fields(summary)]
        for k in (*SUMMARY_KEYS, *means):
            row[k] = summary.get(k, "")
            if row[k] is None:
                row[k] = ""

    def _field_mean(self, key: str) -> bool:
        """Whether ``key`` of a row is the mean of one of the model's fields (not a summary key or a swept one)."""
        return key.endswith("_mean") and key not in SUMMARY_KEYS and key not in self.spec.keys

    def count(self, status: str) -> int:
        return sum(r["status"] == status for r in self.rows.values())

    def write(self) -> None:
        means = {k: None for r in self.rows.values() for k in r if self._field_mean(k)}  # in order, once
        cols = [*self.spec.keys, "run_dir", "status", "reason", *SUMMARY_KEYS, *means]
        buf = io.StringIO()
        w = csv.DictWriter(buf, cols, extrasaction="ignore", restval="", lineterminator="\n")
        w.writeheader()
        for r in self.spec.runs:
            w.writerow(self.rows[r.name])
        atomic_write_text(self.out / CSV_NAME, buf.getvalue())
