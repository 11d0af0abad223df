"""Validated run configuration: TOML tables → frozen pydantic models (unknown keys rejected)."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import __version__

__all__ = ["ConfigError", "RunConfig", "load_config", "apply_overrides", "dump_config", "parse_config"]


class ConfigError(ValueError):
    """A bad configuration: the message is one line naming the key (or file) and what is allowed."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class PerturbationConfig(_Strict):
    """One term A_lm Y_lm of r = R + Σ A_lm Y_lm (real orthonormal harmonics)."""

    l: Annotated[int, Field(ge=0, le=60)]
    m: int
    amplitude: float

    @model_validator(mode="after")
    def _m_range(self):
        if abs(self.m) > self.l:
            raise ValueError(f"|m| must be <= l (got l={self.l}, m={self.m})")
        return self


class SurfaceConfig(_Strict):
    """``[surface]``: the initial surface Γ_0."""

    shape: Literal["sphere", "ellipsoid", "file"] = "sphere"
    radius: Positive = 1.0
    axes: Annotated[list[Positive], Field(min_length=3, max_length=3)] | None = None
    path: str | None = None
    maxh: Annotated[float, Field(gt=0, le=10)] = 0.15
    perturbation: list[PerturbationConfig] = []

    @model_validator(mode="after")
    def _shape_keys(self):
        if self.shape == "ellipsoid" and self.axes is None:
            raise ValueError("shape = 'ellipsoid' needs axes = [a, b, c] (all > 0)")
        if self.shape == "file" and not self.path:
            raise ValueError("shape = 'file' needs path = 'mesh.stl' (STL/OBJ/PLY/VTU/Gmsh)")
        if self.shape == "file" and self.perturbation:
            raise ValueError("perturbation is only available for shape = 'sphere' or 'ellipsoid'")
        return self


class _FluidKeys(_Strict):
    immobility: Literal["jaumann", "material"] = "jaumann"
    rho: NonNegative = 1.0
    upsilon: Positive = 1.0
    xi: float = 0.0
    M: NonNegative = 1.0


class NSHModelConfig(_FluidKeys):
    """``[model]`` for name = "nsh": surface Navier–Stokes–Helfrich (eq. H_R3)."""

    name: Literal["nsh"] = "nsh"
    kappa: Positive = 0.2
    H0: float = 0.0

    def params(self):
        from .models.nsh import NSHParams

        return NSHParams(**self.model_dump(exclude={"name"}))


class LHModelConfig(_FluidKeys):
    """``[model]`` for name = "lh": hydrodynamic surface Landau–Helfrich (eq. full_R3)."""

    name: Literal["lh"] = "lh"
    L: NonNegative = 0.1
    kappa: NonNegative = 0.2
    kappa_bar: NonNegative = 0.2
    H0: float = 0.0
    H0_hat: float = 0.0
    varpi: float = 1.0
    a_hat: float = 0.0

    @model_validator(mode="after")
    def _regime(self):
        from .models.parameters import check_lh

        check_lh(self.params())
        return self

    def params(self):
        from .models.parameters import LHParams

        return LHParams(**self.model_dump(exclude={"name"}))


class BEModelConfig(_FluidKeys):
    """``[model]`` for name = "be": surface Beris–Edwards (eq. BE_R3)."""

    name: Literal["be"] = "be"
    L: NonNegative = 0.1
    a: float = 0.0
    b: float = -27.0
    c: float = 13.5

    @model_validator(mode="after")
    def _regime(self):
        from .models.parameters import check_be

        check_be(self.params())
        return self

    def params(self):
        from .models.parameters import BEParams

        return BEParams(**self.model_dump(exclude={"name"}))


MODEL_CONFIGS: dict[str, type[_Strict]] = {"nsh": NSHModelConfig, "lh": LHModelConfig, "be": BEModelConfig}
ModelConfig = Annotated[Union[tuple(MODEL_CONFIGS.values())], Field(discriminator="name")]


class InitialConfig(_Strict):
    """``[initial]``: V⁰ = velocity + angular_velocity × X; uniform β⁰ = beta (BE, LH; default 2/3)."""

    velocity: Vec3 = [0.0, 0.0, 0.0]
    angular_velocity: Vec3 = [0.0, 0.0, 0.0]
    beta: float = 2.0 / 3.0


class TimeConfig(_Strict):
    """``[time]``: step τ up to t_end (or max_steps); on_failure = "halve_dt" retries a failed step with τ/2
    (at most max_halvings times in a run) and keeps the smaller τ."""

    dt: Annotated[float, Field(gt=0, le=1.0)] = 1e-3
    t_end: NonNegative = 10.0
    max_steps: Annotated[int, Field(ge=0)] | None = None
    on_failure: Literal["stop", "halve_dt"] = "stop"
    max_halvings: Annotated[int, Field(ge=1, le=20)] = 4


class OutputConfig(_Strict):
    """``[output]``: cadence of energy.csv rows and ParaView frames."""

    csv_every: Annotated[int, Field(ge=1)] = 1
    vtk_every: Annotated[int, Field(ge=0)] = 50
    vtk_subdivision: Annotated[int, Field(ge=0, le=4)] = 1
    checkpoint_every: Annotated[int, Field(ge=0)] = 100
    plot: bool = True


class SolverConfig(_Strict):
    """``[solver]``: linear algebra and the area feedback of NUMERICS.md §13."""

    inverse: Literal["pardiso", "umfpack", "sparsecholesky"] = "pardiso"
    area_correction: bool = True
    beta_iterations: Annotated[int, Field(ge=1, le=20)] = 1
    min_angle_deg: Annotated[float, Field(ge=0, lt=60)] = 1.0


class MetaConfig(_Strict):
    """``[meta]``: written into the resolved config; ignored on input."""

    lipidflow_version: str = ""


class RunConfig(_Strict):
    """A whole run: the TOML file's tables."""

    surface: SurfaceConfig = SurfaceConfig()
    model: ModelConfig = NSHModelConfig()
    initial: InitialConfig = InitialConfig()
    time: TimeConfig = TimeConfig()
    output: OutputConfig = OutputConfig()
    solver: SolverConfig = SolverConfig()
    meta: MetaConfig = MetaConfig()


def _format(err: ValidationError, source: str) -> str:
    e = err.errors()[0]
    loc = list(e["loc"])
    if loc[:1] == ["model"] and len(loc) > 1 and loc[1] in MODEL_CONFIGS:
        del loc[1]  # the discriminated-union tag
    loc = ".".join(str(p) for p in loc)
    msg = e["msg"].removeprefix("Value error, ")
    kind = e["type"]
    if kind == "extra_forbidden":
        return f"{source}: unknown key '{loc}'"
    if kind == "missing":
        return f"{source}: missing required key '{loc}'"
    got = e.get("input")
    got_s = "" if isinstance(got, dict) or got is None else f" (got {got!r})"
    return f"{source}: {loc or 'config'}: {msg}{got_s}"


def parse_config(data: dict, source: str = "config") -> RunConfig:
    """Validate a config dict; raise ConfigError with one line on the first problem."""
    data = dict(data)
    model = data.get("model", {})
    if isinstance(model, dict):
        name = model.get("name", "nsh")
        if name not in MODEL_CONFIGS:
            raise ConfigError(f"{source}: model.name: must be one of {sorted(MODEL_CONFIGS)} (got {name!r})")
        data["model"] = {**model, "name": name}
    try:
        cfg = RunConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format(err, source)) from None
    _check_values(cfg, source)
    return cfg


def _check_values(cfg: RunConfig, source: str) -> None:
    import math

    def walk(obj, prefix):
        if isinstance(obj, BaseModel):
            for k in type(obj).model_fields:
                walk(getattr(obj, k), f"{prefix}.{k}" if prefix else k)
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(v, f"{prefix}.{i}")
        elif isinstance(obj, float) and not math.isfinite(obj):
            raise ConfigError(f"{source}: {prefix}: must be a finite number (got {obj!r})")

    walk(cfg, "")
    if cfg.surface.shape == "file":
        p = Path(cfg.surface.path)
        if not p.is_file():
            raise ConfigError(f"{source}: surface.path: mesh file '{p}' does not exist")


def read_toml(path: Path, what: str) -> dict:
    """The table of a TOML file; ConfigError (one line, naming ``what`` and the file) if it is missing or not
    valid TOML."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} '{path}' does not exist")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} '{path}': not valid TOML: {exc}") from None


def load_config(path: str | Path, overrides: list[str] = ()) -> RunConfig:
    """Read a TOML file, apply ``KEY=VALUE`` overrides (dotted keys) and validate.

    A relative ``surface.path`` is resolved against the config file's folder.
    """
    path = Path(path)
    data = read_toml(path, "config file")
    data = apply_overrides(data, overrides, str(path))
    surf = data.get("surface")
    if isinstance(surf, dict) and isinstance(surf.get("path"), str) and not Path(surf["path"]).is_absolute():
        surf["path"] = str((path.parent / surf["path"]).resolve())
    return parse_config(data, f"config '{path}'")


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare word: a string (e.g. --set model.immobility=material)


def apply_overrides(data: dict, overrides: list[str], source: str = "config") -> dict:
    """Apply ``--set a.b.c=VALUE`` (VALUE parsed as TOML, else taken as a string); unknown keys are errors."""
    data = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"--set '{item}': expected KEY=VALUE with a dotted key, e.g. time.dt=5e-3")
        key, text = item.split("=", 1)
        key = key.strip()
        parts = key.split(".")
        if not _known_key(parts, data):
            raise ConfigError(f"--set '{key}': unknown key (tables: surface, model, initial, time, output, solver)")
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set '{key}': '{p}' is not a table")
        node[parts[-1]] = _parse_value(text.strip())
    return data


def _known_key(parts: list[str], data: dict) -> bool:
    fields = RunConfig.model_fields
    if len(parts) != 2 or parts[0] not in fields or parts[0] == "meta":
        return False
    section = parts[0]
    if section == "model":
        name = (data.get("model") or {}).get("name", "nsh")
        cls = MODEL_CONFIGS.get(name)
        return cls is not None and parts[1] in cls.model_fields
    return parts[1] in fields[section].annotation.model_fields


def dump_config(cfg: RunConfig) -> str:
    """The resolved config as TOML, with the package version."""
    data = cfg.model_dump(exclude_none=True)
    data["meta"] = {"lipidflow_version": __version__}
    return tomli_w.dumps(data)
