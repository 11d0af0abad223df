"""Config files: TOML in (:func:`read_toml`, :func:`load_config`), validation of the tables into a
:class:`~lipidflow.config.schema.RunConfig` with one-line errors (:func:`parse_config`), TOML out
(:func:`dump_config`)."""
from __future__ import annotations

import tomllib
from pathlib import Path

import tomli_w
from pydantic import ValidationError

from .._version import __version__
from ..models import registry
from .overrides import apply_overrides
from .errors import ConfigError
from .model_tables import InitialSection, ModelSection, initial_config_class, model_config_class, unknown_initial_key
from .schema import RunConfig

__all__ = ["parse_config", "read_toml", "load_config", "dump_config"]


def _format(err: ValidationError, source: str, prefix: str = "") -> str:
    e = err.errors()[0]
    loc = ".".join(str(p) for p in (*([prefix] if prefix else []), *e["loc"]))
    msg = e["msg"].removeprefix("Value error, ")
    kind = e["type"]
    if kind == "extra_forbidden":
        return f"{source}: unknown key '{loc}'"
    if kind == "missing":
        return f"{source}: missing required key '{loc}'"
    got = e.get("input")
    got_s = "" if isinstance(got, dict) or got is None else f" (got {got!r})"
    return f"{source}: {loc}: {msg}{got_s}" if loc else f"{source}: {msg}"


def _model_section(model, source: str) -> ModelSection:
    if isinstance(model, ModelSection):
        return model
    if not isinstance(model, dict):
        raise ConfigError(f"{source}: model: must be a table (got {model!r})")
    name = model.get("name", "nsh")
    try:
        cls = model_config_class(name) if isinstance(name, str) else None
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    if cls is None:
        raise ConfigError(f"{source}: model.name: must be one of {sorted(registry())} (got {name!r})")
    try:
        return cls.model_validate({**model, "name": name})
    except ValidationError as err:
        raise ConfigError(_format(err, source, "model")) from None


def _initial_section(initial, model: ModelSection, source: str) -> InitialSection:
    """``[initial]`` validated by the class of the model (its fields' keys); a key of no field is named as such."""
    if isinstance(initial, InitialSection):
        return initial
    if not isinstance(initial, dict):
        raise ConfigError(f"{source}: initial: must be a table (got {initial!r})")
    cls = initial_config_class(model.name)
    for key in initial:
        if key not in cls.model_fields:
            raise ConfigError(f"{source}: initial.{key}: {unknown_initial_key(model.name, key)}")
    try:
        return cls.model_validate(initial)
    except ValidationError as err:
        raise ConfigError(_format(err, source, "initial")) from None


def parse_config(data: dict, source: str = "config") -> RunConfig:
    """Validate a config dict into a :class:`RunConfig`.

    Parameters
    ----------
    data : dict
        The tables of a config, as read from TOML or built in code (not modified). A missing ``[model]`` is the
        default model ``name = "nsh"``; ``data["model"]`` may also be a ``ModelSection`` instance, ``data["initial"]``
        an instance of the model's ``[initial]`` class (:func:`~lipidflow.config.initial_config_class`).
    source : str, default "config"
        What the data came from; it starts every error message.

    Returns
    -------
    RunConfig
        The validated, frozen config.

    Raises
    ------
    ConfigError
        With one line on the first problem: an unknown or missing key, a value of the wrong type or out of its
        bounds, an unknown ``model.name``, a parameter regime the model refuses, an ``[initial]`` key that is not a
        field of the model, an initial value outside the range its field declares, or (``surface.shape = "file"``)
        a ``surface.path`` that is not an existing file. Non-finite numbers are rejected by the schema
        (``allow_inf_nan=False``).
    lipidflow.models.registry.PluginError
        An ImportError: a model plugin module (entry point or ``$LIPIDFLOW_MODELS``) cannot be imported.

    See Also
    --------
    load_config : Read, override and validate a TOML file.

    Notes
    -----
    A relative ``surface.path`` is taken as it is (relative to the working directory); :func:`load_config`
    resolves it against the config file's folder first.

    Examples
    --------
    >>> cfg = parse_config({"model": {"name": "be", "L": 0.1}, "time": {"t_end": 1.0}})
    >>> cfg.model.name, cfg.time.t_end
    ('be', 1.0)
    """
    data = dict(data)
    data["model"] = _model_section(data.get("model", {}), source)
    data["initial"] = _initial_section(data.get("initial", {}), data["model"], source)
    try:
        cfg = RunConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format(err, source)) from None
    if cfg.surface.shape == "file" and not Path(cfg.surface.path).is_file():
        raise ConfigError(f"{source}: surface.path: mesh file '{cfg.surface.path}' does not exist")
    return cfg


def read_toml(path: Path, what: str) -> dict:
    """Read the table of a TOML file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.
    what : str
        What the file is (e.g. ``"config file"``), for the error message.

    Returns
    -------
    dict
        The file's top-level table.

    Raises
    ------
    ConfigError
        One line naming ``what`` and the file, if it is missing (not a file) or not valid TOML (or not UTF-8).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} '{path}' does not exist")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} '{path}': not valid TOML: {exc}") from None


def load_config(path: str | Path, overrides: dict | list[str] | tuple = ()) -> RunConfig:
    """Read a TOML file, apply overrides and validate.

    Parameters
    ----------
    path : str or os.PathLike
        The config file.
    overrides : dict or list of str, default ()
        A dict of dotted keys to values (``{"time.t_end": 1.0}``) or ``KEY=VALUE`` strings as on the command line
        (``--set``; VALUE parsed as TOML), applied by :func:`apply_overrides` before validation.

    Returns
    -------
    RunConfig
        The validated config.

    Raises
    ------
    ConfigError
        With one line: the file is missing or not valid TOML, an override is malformed or names an unknown key,
        or the result does not validate (:func:`parse_config`; messages start with ``config '<path>'``).
    lipidflow.models.registry.PluginError
        An ImportError: a model plugin module cannot be imported.

    Notes
    -----
    A relative ``surface.path`` (also one set by an override) is resolved against the config file's folder.

    Examples
    --------
    >>> cfg = load_config("examples/nsh_sym_demo.toml", overrides={"time.t_end": 1.0})
    >>> cfg = load_config("examples/nsh_sym_demo.toml", ["time.t_end=1.0", "model.kappa=0.1"])
    """
    path = Path(path)
    data = read_toml(path, "config file")
    data = apply_overrides(data, overrides, str(path))
    surf = data.get("surface")
    if isinstance(surf, dict) and isinstance(surf.get("path"), str) and not Path(surf["path"]).is_absolute():
        surf["path"] = str((path.parent / surf["path"]).resolve())
    return parse_config(data, f"config '{path}'")




def dump_config(cfg: RunConfig) -> str:
    """Write the resolved config as TOML, with the package version.

    Parameters
    ----------
    cfg : RunConfig
        The config.

    Returns
    -------
    str
        TOML text of every key (defaults included, unset optional keys left out), with
        ``[meta] lipidflow_version`` set to this package's version; :func:`parse_config` reads it back.
    """
    data = cfg.model_dump(exclude_none=True)
    data["meta"] = {"lipidflow_version": __version__}
    return tomli_w.dumps(data)
