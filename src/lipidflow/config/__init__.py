"""Validated run configuration: TOML tables → frozen pydantic models (unknown keys rejected).

One job per module: :mod:`.schema` (the tables and :class:`RunConfig`), :mod:`.model_tables` (``[model]`` and
``[initial]``, derived from the registered model), :mod:`.overrides` (``--set key=value``), :mod:`.files` (read,
validate with one-line errors, write); :mod:`.errors` (ConfigError). Everything is re-exported here.
"""
from .._schema import _Strict
from .files import _format, dump_config, load_config, parse_config, read_toml
from .overrides import apply_overrides
from .errors import ConfigError
from .model_tables import InitialSection, ModelSection, initial_config_class, model_config_class
from .schema import RunConfig

__all__ = ["ConfigError", "RunConfig", "ModelSection", "model_config_class", "InitialSection", "initial_config_class",
           "load_config", "apply_overrides", "dump_config", "parse_config", "read_toml"]
