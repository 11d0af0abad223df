"""lipidflow: fluid deformable surfaces carrying a lipid order parameter (Nitschke, Sischka, Voigt).

Public API: :func:`load_config`, :func:`run`, :func:`open_run`, :class:`Simulation` (see :mod:`lipidflow.api`).
"""
from ._version import __version__
from .api import Run, check_config, open_run, prepare_run, run  # noqa: E402
from .build import build_model, build_simulation, build_stepper, build_surface  # noqa: E402
from .config import ConfigError, RunConfig, load_config, parse_config  # noqa: E402
from .loop import (Callback, IterationInterval, RunFailed, Simulation, TimeInterval,  # noqa: E402
                   WallTimeInterval)
from .models import get_model, register_model, registry  # noqa: E402

__all__ = ["__version__", "load_config", "parse_config", "RunConfig", "ConfigError", "run", "open_run", "Run",
           "prepare_run", "check_config", "Simulation", "Callback", "IterationInterval", "TimeInterval",
           "WallTimeInterval",
           "RunFailed", "build_simulation", "build_surface", "build_model", "build_stepper", "register_model",
           "registry", "get_model"]
