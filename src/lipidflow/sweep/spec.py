"""The sweep file: its runs (the Cartesian product of the swept values), their folder names and overrides."""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..api import check_config
from ..config import ConfigError, apply_overrides, load_config, read_toml

__all__ = ["SweepSpec", "SweepRun", "load_sweep", "run_name", "toml_value", "normalise"]


@dataclass(frozen=True)
class SweepRun:
    """One combination: its folder name, parameter values (sweep-file order) and ``--set`` overrides."""

    name: str
    params: dict
    overrides: tuple[str, ...]


@dataclass
class SweepSpec:
    path: Path
    base: Path                      # absolute
    keys: list[str]                 # sweep-file order
    values: dict[str, list]
    runs: list[SweepRun]
    base_config: dict = field(repr=False)  # the resolved base config (JSON-normalised), identifies the sweep

    def manifest(self) -> dict:
        return {"sweep_file": str(self.path.resolve()), "base": str(self.base), "keys": self.keys,
                "values": self.values, "runs": [r.name for r in self.runs], "base_config": self.base_config}


def toml_value(v: Any) -> str:
    """``v`` as an inline TOML value (the text ``--set key=TEXT`` parses back to ``v``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        items = [f"{k if re.fullmatch(r'[A-Za-z0-9_-]+', k) else json.dumps(k)} = {toml_value(x)}"
                 for k, x in v.items()]
        return "{ " + ", ".join(items) + " }" if items else "{}"
    raise TypeError(f"unsupported value type {type(v).__name__} ({v!r})")


def _name_text(v: Any) -> str:
    return v if isinstance(v, str) else toml_value(v).replace(" ", "")


_UNSAFE = re.compile(r"[^A-Za-z0-9._=+-]+")


def run_name(params: dict) -> str:
    """Stable folder name of a combination: ``key=value`` sorted by key, joined by ``__``.

    Characters other than letters, digits and ``._=+-`` become ``_``; a name that changed that way or is longer
    than 120 characters gets the first 8 hex digits of the SHA-1 of the exact text appended (still stable).
    """
    raw = "__".join(f"{k}={_name_text(params[k])}" for k in sorted(params))
    safe = _UNSAFE.sub("_", raw).strip("_") or "run"
    if safe != raw or len(safe) > 120:
        safe = f"{safe[:100]}__{hashlib.sha1(raw.encode()).hexdigest()[:8]}"
    return safe


def normalise(d: dict) -> dict:
    """``d`` as JSON gives it back (for comparing a stored base config with the current one)."""
    return json.loads(json.dumps(d, sort_keys=True))


def _flatten(table: dict, prefix: str = "") -> list[tuple[str, Any]]:
    items = []
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):  # unquoted dotted keys (model.kappa = [...]) arrive as nested tables
            items += _flatten(v, key)
        else:
            items.append((key, v))
    return items


def _check_run(cfg, src: str, name: str, meshes: set) -> None:
    """:func:`~lipidflow.api.check_config` of each run: this machine's memory, the mesh file of a
    ``surface.shape = "file"`` run (each file read once)."""
    if cfg.surface.shape == "file" and cfg.surface.path in meshes:
        return
    try:
        check_config(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{src}: run '{name}': {exc}") from None
    if cfg.surface.shape == "file":
        meshes.add(cfg.surface.path)


def _read_base(data: dict, path: Path, src: str) -> tuple[Path, Any, dict]:
    """(absolute base path, its RunConfig, its raw TOML) of the sweep file's ``base``."""
    if "base" not in data:
        raise ConfigError(f"{src}: missing required key 'base' (the base config, relative to the sweep file)")
    if not isinstance(data["base"], str) or not data["base"]:
        raise ConfigError(f"{src}: base: must be a file name (got {data['base']!r})")
    base = Path(data["base"]).expanduser()
    base = (base if base.is_absolute() else path.parent / base).resolve()
    if not base.is_file():
        raise ConfigError(f"{src}: base: config file '{base}' does not exist")
    try:
        base_cfg = load_config(base)
    except ConfigError as exc:
        raise ConfigError(f"{src}: base: {exc}") from None
    return base, base_cfg, read_toml(base, "config file")


def _read_table(data: dict, src: str) -> tuple[list[str], dict, dict]:
    """(keys in sweep-file order, key → values, key → values as TOML text) of the ``[sweep]`` table."""
    table = data.get("sweep")
    if table is None:
        raise ConfigError(f"{src}: missing required table [sweep] (lists under quoted dotted keys, "
                          "e.g. \"model.kappa\" = [0.1, 0.2])")
    if not isinstance(table, dict):
        raise ConfigError(f"{src}: sweep: must be a table of lists (got {table!r})")
    items = _flatten(table)
    if not items:
        raise ConfigError(f"{src}: [sweep] is empty (give lists under quoted dotted keys, "
                          "e.g. \"model.kappa\" = [0.1, 0.2])")
    keys, values, texts = [], {}, {}
    for key, vals in items:
        if key in values:
            raise ConfigError(f"{src}: [sweep] '{key}': given twice")
        if not isinstance(vals, list):
            raise ConfigError(f"{src}: [sweep] '{key}': must be a list of values (got {vals!r})")
        if not vals:
            raise ConfigError(f"{src}: [sweep] '{key}': empty list (give at least one value)")
        try:
            tx = [toml_value(v) for v in vals]
        except TypeError as exc:
            raise ConfigError(f"{src}: [sweep] '{key}': {exc}") from None
        dup = next((t for t in tx if tx.count(t) > 1), None)
        if dup is not None:
            raise ConfigError(f"{src}: [sweep] '{key}': value {dup} given twice")
        keys.append(key)
        values[key], texts[key] = vals, tx
    return keys, values, texts


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file; every combination's config is validated (raise ConfigError, one line)."""
    path = Path(path)
    src = f"sweep '{path}'"
    data = read_toml(path, "sweep file")
    for k in data:
        if k not in ("base", "sweep"):
            raise ConfigError(f"{src}: unknown key '{k}' (expected base = \"case.toml\" and a [sweep] table)")
    base, base_cfg, raw_base = _read_base(data, path, src)
    keys, values, texts = _read_table(data, src)
    # model.name first: which model.* keys exist depends on it (as for --set)
    order = sorted(keys, key=lambda k: k != "model.name")
    for key in keys:  # key errors first, with the messages of --set
        pre = [f"model.name={texts['model.name'][0]}"] if "model.name" in values and key != "model.name" else []
        try:
            apply_overrides(raw_base, [*pre, f"{key}={texts[key][0]}"], str(base))
        except ConfigError as exc:
            raise ConfigError(f"{src}: [sweep] {exc}") from None
    runs, seen, meshes = [], {}, set()
    for combo in itertools.product(*(range(len(values[k])) for k in keys)):
        idx = dict(zip(keys, combo))
        params = {k: values[k][idx[k]] for k in keys}
        name = run_name(params)
        overrides = tuple(f"{k}={texts[k][idx[k]]}" for k in order)
        if name in seen:
            raise ConfigError(f"{src}: [sweep] runs {seen[name]} and {overrides} get the same folder name '{name}'")
        seen[name] = overrides
        try:
            cfg = load_config(base, list(overrides))
        except ConfigError as exc:
            raise ConfigError(f"{src}: run '{name}': {exc}") from None
        _check_run(cfg, src, name, meshes)
        runs.append(SweepRun(name, params, overrides))
    return SweepSpec(path, base, keys, values, runs, normalise(base_cfg.model_dump(exclude={"meta"})))
