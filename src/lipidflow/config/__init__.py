"""Validated run configuration: TOML tables → frozen pydantic models (unknown keys rejected).

One job per module: :mod:`.schema` (the tables, ``[model]`` from the registry), :mod:`.overrides` (``--set
key=value``), :mod:`.files` (read, validate with one-line errors, write). Everything is re-exported here.
"""
from .._schema import _Strict
from .files import _format, dump_config, load_config, parse_config, read_toml
from .overrides import apply_overrides
from .schema import ConfigError, ModelSection, RunConfig, model_config_class

__all__ = ["ConfigError", "RunConfig", "ModelSection", "model_config_class", "load_config", "apply_overrides",
           "dump_config", "parse_config", "read_toml"]
