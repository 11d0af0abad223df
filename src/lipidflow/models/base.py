"""Model contract (docs/numerics.md §0, §2): a model is its parameters, a list of (σ, η) stress contributions, its
energy densities and, optionally, extra scalar unknowns with their own sub-step (β of BE and LH).

A model module declares everything about the model in one place: the ``Params`` dataclass (one
:func:`param` per parameter: type, bounds, default, doc, the paper's symbol), the stresses, the energies and
the extra fields. The config layer derives the ``[model]`` table from ``Params``; the stepper, the
diagnostics, the ParaView output and the checkpoint pick up the extra fields from :meth:`Model.fields`.
"""
from __future__ import annotations

import dataclasses
import inspect
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Literal, get_args, get_origin, get_type_hints

import ngsolve as ngs

__all__ = ["Fields", "Stress", "Model", "OrderParameterModel", "ScalarField", "ParameterError", "param",
           "document_params",
           "param_specs", "ParamSpec", "check_bounds", "FluidParams", "TWO_THIRDS", "BETA_RANGE"]

CF = ngs.CoefficientFunction
TWO_THIRDS = 2.0 / 3.0


class ParameterError(ValueError):
    """A parameter set outside its admissible regime; the message prints the inequality and the numbers."""


# ---------------------------------------------------------------------------------------------- parameters
def param(default, *, symbol: str, doc: str, gt: float | None = None, ge: float | None = None,
          lt: float | None = None, le: float | None = None):
    """Declare one model parameter: its default, the paper's symbol, a one-line doc and its bounds.

    The type is the dataclass annotation (``float`` or a ``Literal`` of choices). Bounds are checked by
    :func:`check_bounds` (models) and by the config layer (``[model]`` keys), from this one declaration.
    """
    bounds = {k: v for k, v in (("gt", gt), ("ge", ge), ("lt", lt), ("le", le)) if v is not None}
    return field(default=default, metadata={"symbol": symbol, "doc": doc, "bounds": bounds})


@dataclass(frozen=True)
class ParamSpec:
    """What the config layer and the docs need to know of one parameter."""

    name: str
    type: Any
    default: Any
    symbol: str
    doc: str
    bounds: dict

    @property
    def choices(self) -> tuple | None:
        return get_args(self.type) if get_origin(self.type) is Literal else None

    @property
    def bounds_text(self) -> str:
        """The bounds for a reader, e.g. "≥ 0, < 1" ("" if none)."""
        signs = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}
        return ", ".join(f"{signs[k]} {v:g}" for k, v in self.bounds.items())


def param_specs(params_cls) -> list[ParamSpec]:
    """The declared parameters of a Params dataclass, in declaration order."""
    hints = get_type_hints(params_cls, include_extras=True)
    out = []
    for f in dataclasses.fields(params_cls):
        md = f.metadata
        out.append(ParamSpec(f.name, hints[f.name], f.default, md.get("symbol", f.name), md.get("doc", ""),
                             dict(md.get("bounds", {}))))
    return out


def document_params(params_cls):
    """Class decorator: append to a Params dataclass's docstring the numpydoc ``Parameters`` section of its
    :func:`param` declarations (name, type, default, symbol, doc, bounds), before its ``Notes``/``Examples``, so
    the documentation of a parameter is its one declaration."""
    if params_cls.__doc__ is None:  # python -OO
        return params_cls
    lines = ["Parameters", "----------"]
    for s in param_specs(params_cls):
        kind = "{%s}" % ", ".join(f'"{c}"' for c in s.choices) if s.choices else getattr(s.type, "__name__", "float")
        default = f'"{s.default}"' if isinstance(s.default, str) else repr(s.default)
        lines += [f"{s.name} : {kind}, default {default}",
                  f"    {s.symbol}, {s.doc}" + (f" ({s.bounds_text})" if s.bounds else "") + "."]
    doc = inspect.cleandoc(params_cls.__doc__)
    cut = min([m.start() for m in re.finditer(r"^(Notes|Examples)\n-+$", doc, re.M)] + [len(doc)])
    params_cls.__doc__ = doc[:cut].rstrip() + "\n\n" + "\n".join(lines) + "\n\n" + doc[cut:]
    return params_cls


_OPS = {"gt": (">", lambda v, b: v > b), "ge": (">=", lambda v, b: v >= b),
        "lt": ("<", lambda v, b: v < b), "le": ("<=", lambda v, b: v <= b)}


def check_bounds(p) -> None:
    """Raise ParameterError naming the first parameter outside its declared bounds or choices."""
    for s in param_specs(type(p)):
        v = getattr(p, s.name)
        if s.choices is not None:
            if v not in s.choices:
                raise ParameterError(f"{s.name} must be one of {', '.join(map(repr, s.choices))}: {s.name} = {v!r}")
            continue
        for key, bound in s.bounds.items():
            op, ok = _OPS[key]
            if not ok(v, bound):
                raise ParameterError(f"{s.name} {op} {bound:g} violated: {s.name} = {v:g}")


@dataclass(frozen=True)
class FluidParams:
    """The fluid parameters every model shares (paper eq. H_R3, BE_R3, full_R3)."""

    rho: float = param(1.0, symbol="ρ", ge=0, doc="mass density; 0 is the Stokes limit")
    upsilon: float = param(1.0, symbol="υ", gt=0, doc="viscosity")
    xi: float = param(0.0, symbol="ξ", doc="anisotropy of the viscosity, υ(1 + ξβ/2)²")
    M: float = param(1.0, symbol="M", ge=0, doc="immobility (used by the material model and the β rate)")
    immobility: Literal["jaumann", "material"] = param("jaumann", symbol="Φ",
                                                       doc="immobility model: Jaumann (J) or material (m)")

    @property
    def delta(self) -> int:
        """δ^Φ_m: 1 for the material model (Φ = m), 0 for the Jaumann model (Φ = J)."""
        return 1 if self.immobility == "material" else 0

    @property
    def m_beta(self) -> float:
        """Prefactor of the molecular equation, M + υξ²/2 (eq. BE_mol, full_R3_mol)."""
        return self.M + self.upsilon * self.xi**2 / 2


# ---------------------------------------------------------------------------------------------- fields
@dataclass
class Fields:
    """What a stress term may use at a quadrature point of Γ_h^n.

    ``V`` and ``H`` are trial functions when the system is assembled and GridFunctions when the dissipation
    is evaluated. ``nu``, ``P``, ``II`` are the explicit geometry of Γ_h^n; ``beta`` the order parameter
    (the constant 2/3 for models without one); ``extra`` the model's extra fields by name.
    """

    V: Any
    H: Any
    nu: CF
    P: CF
    II: CF
    beta: Any = TWO_THIRDS
    K: Any = None
    extra: dict = field(default_factory=dict)

    @classmethod
    def on(cls, surface, V, H, fields: dict, K=None) -> "Fields":
        """The fields on the current surface: its explicit geometry, β = ``fields["beta"]`` (2/3 for a model
        without it), K_h and the extra fields."""
        return cls(V=V, H=H, nu=surface.normal, P=surface.projection, II=surface.shape_operator,
                   beta=fields.get("beta", TWO_THIRDS), K=K, extra=dict(fields))


@dataclass(frozen=True)
class ScalarField:
    r"""An extra scalar P2 unknown φ of a model and its sub-step (solved before the fluid step, docs/numerics.md §4):

    .. math:: \frac{m}{τ}(φ, ψ) + m(∇φ·w^n, ψ) + L(∇φ, ∇ψ) − (g(φ^*; H^n, K_h^n) φ, ψ) = \frac{m}{τ}(φ^n, ψ)

    ``mobility`` m, ``diffusion`` L, ``reaction`` g (pointwise, with the lagged φ^*; None for none) and
    ``dissipation`` c: the sub-step adds c‖φ̇‖² to the dissipation rate D (φ̇ = (φ^{n+1} − φ^n)/τ + ∇φ·w^n).
    ``initial`` is φ⁰ (a number or a CoefficientFunction), replaced by ``[initial] <name>`` when a config gives
    one; ``gauss_curvature`` asks the stepper for K_h; ``frozen`` skips the sub-step (φ stays φ⁰).

    What the config and the diagnostics read: ``doc`` (what φ is, for the config reference), ``initial_range``
    (the closed interval every initial value given in ``[initial]`` must lie in; None: any), and ``domains``
    (None, or the function (H, K) ↦ level that splits φ into Lo/Ld domains on a surface of constant curvature:
    the field then has the domain columns of energy.csv, docs/lold.md §5; at most one field of a model).
    The names of a model's fields, their ``doc`` and ``initial_range`` must not depend on its parameters (the
    config's ``[initial]`` keys are read from the model at its default parameters).
    """

    name: str
    mobility: float
    diffusion: float
    reaction: Callable | None = None
    dissipation: float = 0.0
    initial: Any = 0.0
    gauss_curvature: bool = False
    frozen: bool = False
    doc: str = ""
    initial_range: tuple[float, float] | None = None
    domains: Callable[[float, float], float] | None = None


#: the admissible initial β. β = 2S/3 is the normal eigenvalue of the uniaxial Q = S(ν⊗ν − Id/3) (paper eq.
#: QAnsatz), and the scalar order of a uniaxial Q-tensor lies in S ∈ [−1/2, 1] (all molecules in the tangent
#: plane … all along ν), so β ∈ [−1/3, 2/3]. The interval is widened by 10 % of 2/3 at both ends, because the
#: models' Landau energies do not confine β to it: their equilibria lie above 2/3 (the LH benchmark relaxes to
#: 0.6829 and its runs reach 0.703, docs/numerics.md §12, I11), and a run must be able to start from such a state.
BETA_RANGE = (-1.0 / 3.0 - TWO_THIRDS / 10, TWO_THIRDS + TWO_THIRDS / 10)


# ---------------------------------------------------------------------------------------------- stresses
class Stress(ABC):
    r"""A stress contribution Σ = σ + ν⊗η (modulo P, absorbed in the pressure).

    Its weak left-hand-side term in the momentum equation (docs/numerics.md eq. 0.1) is
    :math:`(\sigma, G(W)) + (\eta, n(W))`. ``implicit`` returns the part linear in the unknowns
    (V^{n+1}, H^{n+1}); ``explicit`` the known part, moved to the right-hand side with opposite sign.
    A ``dissipative`` stress is a viscous one: tested with W = V it gives its share of the
    dissipation rate D (paper, section energy_rate).
    """

    label: ClassVar[str] = ""
    dissipative: ClassVar[bool] = False

    def implicit(self, f: Fields) -> tuple[CF | None, CF | None]:
        return None, None

    def explicit(self, f: Fields) -> tuple[CF | None, CF | None]:
        return None, None


# ---------------------------------------------------------------------------------------------- models
class Model(ABC):
    """A hydrodynamic surface model on an evolving surface.

    Subclasses set ``Params`` (a frozen dataclass of :func:`param` declarations, deriving from
    :class:`FluidParams`), optionally ``check`` (cross-parameter regimes), and provide the stresses and the
    potential energy densities. Register with :func:`lipidflow.models.register_model`.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type] = FluidParams

    def __init__(self, params):
        check_bounds(params)
        self.check(params)
        self.params = params

    @classmethod
    def check(cls, params) -> None:
        """Cross-parameter conditions (regimes); raise ParameterError. Bounds are checked before."""

    @property
    def rho(self) -> float:
        return self.params.rho

    @abstractmethod
    def stresses(self) -> list[Stress]:
        """The (σ, η) pairs of the model, in the order of the paper's tables."""

    @abstractmethod
    def energy_densities(self, f: Fields) -> dict[str, CF]:
        """Potential energy densities by term (integrated over Γ_h by the diagnostics)."""

    def fields(self) -> list[ScalarField]:
        """Extra scalar unknowns (none for a purely fluid model)."""
        return []

    def rigid_rotations_free(self) -> bool:
        """Whether rigid rotations cost no dissipation (true unless a material immobility damps them)."""
        return not (getattr(self.params, "delta", 0) and getattr(self.params, "M", 0) > 0)

    @property
    def helfrich_kappa(self) -> float:
        """κ in the paper's plotted U_H = ∫ κ/2 H² (Fig. results: κ/2 = L = 0.1 for every model)."""
        return self.params.kappa


class OrderParameterModel(Model):
    """A model with the scalar order β (BE, LH): the molecular equation (docs/numerics.md §4),

    (M + υξ²/2) β̇ = L Δ_C β + β g(β; H, K),  β̇ = ∂_t β + ∇β·(V − V_o),

    declared as the extra field "beta" with dissipation (3/2)(M + υξ²/2)‖β̇‖² (section energy_rate).
    """

    def __init__(self, params, freeze_beta: bool = False):
        super().__init__(params)
        if not params.m_beta > 0:  # m_β = 0 would make the β-step return β ≡ 0 (its right-hand side vanishes)
            raise ParameterError(f"M + upsilon*xi^2/2 > 0 violated (the rate coefficient of the beta equation): "
                                 f"M = {params.M:g}, xi = {params.xi:g}")
        self.freeze_beta = freeze_beta

    @property
    def m_beta(self) -> float:
        return self.params.m_beta

    @property
    def L(self) -> float:
        """Elastic parameter L (coefficient of Δ_C β)."""
        return self.params.L

    @abstractmethod
    def molecular_g(self, beta, H, K) -> CF:
        """g in the molecular force L Δβ + β g(β; H, K) (pointwise; lagged in the Picard step)."""

    def effective_well(self, H: float, K: float):
        """The double well of β at fixed curvature (H, K) (:class:`~lipidflow.models.wells.EffectiveWell`), or
        None if the model has none; BE and LH return theirs."""
        return None

    def domain_level(self, H: float, K: float) -> float:
        """The β level of the Lo/Ld domain diagnostics at fixed curvature: the midpoint β_o/2 of the two minima of
        :meth:`effective_well`, or 1/3 (half the ordered 2/3) when the well has no second minimum."""
        well = self.effective_well(H, K)
        return well.threshold if well is not None and well.has_two_minima else TWO_THIRDS / 2

    def fields(self) -> list[ScalarField]:
        m = self.m_beta
        return [ScalarField("beta", mobility=m, diffusion=self.L, reaction=self.molecular_g, dissipation=1.5 * m,
                            initial=TWO_THIRDS, gauss_curvature=True, frozen=self.freeze_beta,
                            doc="order parameter β, the normal eigenvalue of Q = β(ν⊗ν − P/2)",
                            initial_range=BETA_RANGE, domains=self.domain_level)]
