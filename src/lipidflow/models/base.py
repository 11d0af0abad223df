"""Model contract: a model is a list of (σ, η) stress contributions plus energies (NUMERICS.md §0, §2)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import ngsolve as ngs

__all__ = ["Fields", "Stress", "Model", "OrderParameterModel", "MODELS", "register_model"]

CF = ngs.CoefficientFunction


@dataclass
class Fields:
    """What a stress term may use at a quadrature point of Γ_h^n.

    ``V`` and ``H`` are trial functions when the system is assembled and GridFunctions when the dissipation
    is evaluated. ``nu``, ``P``, ``II`` are the explicit geometry of Γ_h^n.
    """

    V: Any
    H: Any
    nu: CF
    P: CF
    II: CF
    beta: Any = 2.0 / 3.0
    K: Any = None


class Stress(ABC):
    r"""A stress contribution Σ = σ + ν⊗η (modulo P, absorbed in the pressure).

    Its weak left-hand-side term in the momentum equation (NUMERICS.md eq. 0.1) is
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


MODELS: dict[str, type["Model"]] = {}


def register_model(name: str):
    """Class decorator adding a model to the registry used by the config layer and contract tests."""

    def deco(cls):
        cls.name = name
        MODELS[name] = cls
        return cls

    return deco


class Model(ABC):
    """A hydrodynamic surface model on an evolving surface.

    Subclasses provide ``params`` (frozen dataclass with at least ``rho``, ``kappa``), ``delta``
    (1 = material immobility Φ = m, 0 = Jaumann Φ = J), the stresses and the potential energy density.
    """

    name: ClassVar[str] = ""

    def __init__(self, params):
        self.params = params

    @property
    def rho(self) -> float:
        return self.params.rho

    @abstractmethod
    def stresses(self) -> list[Stress]:
        """The (σ, η) pairs of the model, in the order of the paper's tables."""

    @abstractmethod
    def energy_densities(self, f: Fields) -> dict[str, CF]:
        """Potential energy densities by term (integrated over Γ_h by the diagnostics)."""

    def rigid_rotations_free(self) -> bool:
        """Whether rigid rotations cost no dissipation (true unless a material immobility damps them)."""
        return not (getattr(self.params, "delta", 0) and getattr(self.params, "M", 0) > 0)

    @property
    def helfrich_kappa(self) -> float:
        """κ in the paper's plotted U_H = ∫ κ/2 H² (Fig. results: κ/2 = L = 0.1 for every model)."""
        return self.params.kappa


class OrderParameterModel(Model):
    """A model with the scalar order β (BE, LH): adds the molecular equation (NUMERICS.md §4),

    (M + υξ²/2) β̇ = L Δ_C β + β g(β; H, K),  β̇ = ∂_t β + ∇β·(V − V_o).
    """

    freeze_beta: bool = False

    @property
    def m_beta(self) -> float:
        return self.params.m_beta

    @property
    @abstractmethod
    def L(self) -> float:
        """Elastic parameter L (coefficient of Δ_C β)."""

    @abstractmethod
    def molecular_g(self, beta, H, K) -> CF:
        """g in the molecular force L Δβ + β g(β; H, K) (pointwise; lagged in the Picard step)."""
