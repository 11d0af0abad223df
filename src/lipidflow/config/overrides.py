"""The override language: ``--set table.key=VALUE`` (VALUE parsed as TOML) and ``{"table.key": value}`` dicts,
applied to a config's tables before validation; unknown keys are errors."""
from __future__ import annotations

import copy
import tomllib
from typing import Any

from .errors import ConfigError
from .model_tables import initial_config_class, model_config_class, unknown_initial_key
from .schema import RunConfig

__all__ = ["apply_overrides"]


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare word: a string (e.g. --set model.immobility=material)


def apply_overrides(data: dict, overrides: dict | list[str] | tuple, source: str = "config") -> dict:
    """Apply overrides to a config dict; unknown keys are errors.

    Parameters
    ----------
    data : dict
        The config tables (not modified).
    overrides : dict or list of str
        ``{"a.b": value}`` (values used as given) or ``["a.b=VALUE", ...]`` (VALUE parsed as TOML, else taken as
        a string, e.g. ``model.immobility=material``).
    source : str, default "config"
        Not used: the messages name the override (``override '…'`` for a dict, ``--set '…'`` for strings).

    Returns
    -------
    dict
        A deep copy of ``data`` with the overrides applied, in order (not validated: see :func:`parse_config`).

    Raises
    ------
    ConfigError
        If a string has no ``=``; a key is not ``table.key`` with a known table (``surface``, ``model``,
        ``initial``, ``time``, ``output``, ``solver``, ``constraints``, ``remesh``,
        ``contact``) and one of its keys (for ``model``: a key
        of the named model; for ``initial``: velocity, angular_velocity or a field of the named model); or the
        key's table in ``data`` is not a table.

    Notes
    -----
    A ``model.*`` key must be a parameter, an ``initial.*`` key V⁰ or a field of the model named in the data at
    that point (``"nsh"`` without a name): put ``model.name`` first when changing the model.

    Examples
    --------
    >>> apply_overrides({"time": {"dt": 1e-3}}, ["time.dt=5e-3", "model.name=be", "model.L=0.2"])
    {'time': {'dt': 0.005}, 'model': {'name': 'be', 'L': 0.2}}
    """
    data = copy.deepcopy(data)
    label = "--set"
    if isinstance(overrides, dict):
        label = "override"
        items = [(str(k), v) for k, v in overrides.items()]
    else:
        items = []
        for item in overrides:
            if "=" not in item:
                raise ConfigError(f"--set '{item}': expected KEY=VALUE with a dotted key, e.g. time.dt=5e-3")
            key, text = item.split("=", 1)
            items.append((key.strip(), _parse_value(text.strip())))
    given = {k for k, _ in items}
    for key, value in items:
        parts = key.split(".")
        if not _known_key(parts, data):
            if parts[0] == "initial" and len(parts) == 2 and _initial_class(data) is not None:
                raise ConfigError(f"{label} '{key}': {unknown_initial_key(_model_name(data), parts[1])}")
            raise ConfigError(f"{label} '{key}': unknown key (tables: surface, model, initial, time, output, solver, "
                              "constraints, remesh, contact)")
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{label} '{key}': '{p}' is not a table")
        node[parts[-1]] = value
        if parts[0] == "output" and parts[1].rsplit("_", 1)[-1] in ("every", "dt"):
            # a cadence replaces the file's other form of it (steps vs simulated time), e.g. vtk_every=0 over
            # vtk_dt; both forms among the overrides stay a conflict (the schema refuses them)
            what, unit = parts[1].rsplit("_", 1)
            other = f"{what}_{'dt' if unit == 'every' else 'every'}"
            if f"output.{other}" not in given:
                node.pop(other, None)
    return data


def _model_name(data: dict):
    return (data.get("model") or {}).get("name", "nsh")


def _initial_class(data: dict):
    """The ``[initial]`` class of the model named in ``data`` (None for an unknown name)."""
    try:
        return initial_config_class(_model_name(data))
    except ConfigError:
        return None


def _known_key(parts: list[str], data: dict) -> bool:
    fields = RunConfig.model_fields
    if len(parts) != 2 or parts[0] not in fields or parts[0] == "meta":
        return False
    section = parts[0]
    if section == "model":
        try:
            cls = model_config_class(_model_name(data))
        except ConfigError:
            return False
    elif section == "initial":
        cls = _initial_class(data)
    else:
        cls = fields[section].annotation
    return cls is not None and parts[1] in cls.model_fields
