"""The tables a registered model defines: ``[model]`` (its Params, :func:`model_config_class`) and ``[initial]``
(V⁰ and the initial values of its fields, :func:`initial_config_class`), and the check of those values against
the ranges the model's fields declare."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, create_model, model_validator

from .._schema import _Strict
from ..geometry.initial_fields import InitialTable, InitialValue, initial_value_range
from ..models import ParameterError, get_model, param_specs, registry
from .errors import ConfigError

__all__ = ["ModelSection", "model_config_class", "InitialSection", "initial_config_class", "model_fields",
           "check_initial_values", "unknown_initial_key"]

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class ModelSection(_Strict):
    """``[model]``: ``name`` picks a registered model; the other keys are that model's Params (declared once, in
    the model's module: type, bounds, default, doc). Built by :func:`model_config_class`."""

    name: str

    def params(self):
        """The model's Params dataclass of these values."""
        return type(self).params_class(**self.model_dump(exclude={"name"}))


def _annotation(spec):
    return Annotated[spec.type, Field(description=f"{spec.symbol}: {spec.doc}", **spec.bounds)]


_CONFIG_CLASSES: dict[type, type[ModelSection]] = {}


def model_config_class(name: str) -> type[ModelSection]:
    """The pydantic class of ``[model]`` for the registered model ``name`` (derived from its Params)."""
    try:
        cls = get_model(name)
    except KeyError:
        raise ConfigError(f"model.name: must be one of {sorted(registry())} (got {name!r})") from None
    if cls not in _CONFIG_CLASSES:
        fields = {s.name: (_annotation(s), s.default) for s in param_specs(cls.Params)}

        def _regime(self):
            try:
                cls(self.params())   # bounds (again) and the model's cross-parameter checks
            except ParameterError as exc:
                raise ValueError(str(exc)) from None
            return self

        sub = create_model(f"{cls.__name__}Config", __base__=ModelSection,
                           __validators__={"_regime": model_validator(mode="after")(_regime)},
                           name=(Literal[name], name), **fields)
        sub.params_class = cls.Params
        sub.__doc__ = f"``[model]`` for name = {name!r}: {(cls.__doc__ or '').splitlines()[0]}"
        _CONFIG_CLASSES[cls] = sub
    return _CONFIG_CLASSES[cls]


class InitialSection(_Strict):
    """``[initial]``: V⁰ = velocity + angular_velocity × X, and initial values of the model's fields by their
    names, each a number (uniform) or a table ``[initial.<field>]`` with mean, perturbation (spherical
    harmonics), patch / patches (caps of a given angular radius and value, smoothed over width_deg) and noise
    with seed (geometry/initial_fields.py); an unset field starts at the model's declared value. A value must lie
    in the range the field declares. Built per model by ``initial_config_class``."""

    velocity: Vec3 = [0.0, 0.0, 0.0]
    """Uniform initial velocity V⁰ (tangentially projected on Γ_0)."""
    angular_velocity: Vec3 = [0.0, 0.0, 0.0]
    """Rigid rotation ω: ω × X is added to V⁰."""

    def field_values(self) -> dict:
        """The initial values given for the model's fields, by name (unset ones left out)."""
        return {k: v for k in type(self).model_fields if k not in InitialSection.model_fields
                and (v := getattr(self, k)) is not None}


_INITIAL_CLASSES: dict[type, type[InitialSection]] = {}


def model_fields(name: str) -> list:
    """The extra fields (:class:`~lipidflow.models.base.ScalarField`) of the registered model ``name`` at its
    default parameters: their names, docs and admissible ranges (which must not depend on the parameters)."""
    cls = get_model(name)
    return cls(cls.Params()).fields()


def _range_text(r) -> str:
    return f"[{r[0]:.4g}, {r[1]:.4g}]"


def initial_config_class(name: str) -> type[InitialSection]:
    """The pydantic class of ``[initial]`` for the registered model ``name``: velocity, angular_velocity and one
    optional key per field of the model (:func:`model_fields`)."""
    model_config_class(name)  # the ConfigError of an unknown name
    cls = get_model(name)
    if cls not in _INITIAL_CLASSES:
        keys = {}
        for f in model_fields(name):
            declared = f" ({f.initial:.6g})" if isinstance(f.initial, (int, float)) else ""
            doc = (f"Initial {f.doc or f.name}: a number (uniform) or an ``[initial.{f.name}]`` table; unset: the "
                   f"model's value{declared}.")
            allowed = {"allowed": _range_text(f.initial_range)} if f.initial_range else None  # the config reference
            keys[f.name] = (Annotated[InitialValue | None, Field(description=doc, json_schema_extra=allowed)], None)
        sub = create_model(f"{cls.__name__}Initial", __base__=InitialSection, **keys)
        sub.__doc__ = f"``[initial]`` for model.name = {name!r}: " + InitialSection.__doc__.split(": ", 1)[1]
        _INITIAL_CLASSES[cls] = sub
    return _INITIAL_CLASSES[cls]


def unknown_initial_key(name: str, key: str) -> str:
    """Why ``initial.<key>`` is refused when neither V⁰ nor a field of model ``name`` has it."""
    fields = [f.name for f in model_fields(name)]
    return (f"model '{name}' has no field '{key}' ([initial] takes velocity, angular_velocity"
            f"{''.join(', ' + f for f in fields)})")


def check_initial_values(model: ModelSection, initial: InitialSection) -> None:
    """Raise ValueError (one line naming the key and the allowed range) unless every initial value given lies in
    the range its field declares (a table: :func:`~lipidflow.geometry.initial_fields.initial_value_range`), and
    a table without ``mean`` belongs to a field whose declared initial value is a number."""
    specs = {f.name: f for f in get_model(model.name)(model.params()).fields()}
    for key, value in initial.field_values().items():
        spec = specs[key]
        declared = spec.initial if isinstance(spec.initial, (int, float)) else None
        if isinstance(value, InitialTable) and value.mean is None and declared is None:
            raise ValueError(f"initial.{key}.mean: required (model '{model.name}' gives {key} no uniform initial "
                             "value)")
        if spec.initial_range is None:
            continue
        lo, hi = initial_value_range(value, declared)
        if lo < spec.initial_range[0] or hi > spec.initial_range[1]:
            got = (f"the table's values reach [{lo:.4g}, {hi:.4g}]" if isinstance(value, InitialTable)
                   else f"got {value:g}")
            raise ValueError(f"initial.{key}: must be in {_range_text(spec.initial_range)}, the range model "
                             f"'{model.name}' declares for {key} ({got})")
