"""Hydrodynamic surface Landau–Helfrich model for asymmetric bilayers (paper eq. full_R3, Tables
quantities_full_R3_fluid and quantities_full_R3_mol; docs/numerics.md §2, §4)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import ngsolve as ngs

from ..discretization.surface_ops import E, grad_s, n_of
from .base import (TWO_THIRDS, Fields, FluidParams, OrderParameterModel, ParameterError, Stress, check_bounds,
                   document_params, param)
from .registry import register_model
from .wells import EffectiveWell

__all__ = ["LHParams", "check_lh", "lh_to_ldg", "lh_to_be_coefficients", "lh_well", "double_well", "lh_energy_density", "NematicViscous", "LH1", "LH0", "MaterialImmobility",
           "LHGaussian", "HydrodynamicSurfaceLandauHelfrich"]


@document_params
@dataclass(frozen=True)
class LHParams(FluidParams):
    """The seven LH material parameters (Table material_parameter) plus the fluid ones.


    Notes
    -----
    Each field is declared once, with :func:`~lipidflow.models.base.param` (symbol, bounds, default, doc); the
    ``[model]`` keys of ``name = "lh"`` are derived from them. The dataclass itself checks nothing: the
    bounds and the regimes of ``check_lh`` (κ̄ ≤ κ, eq. ``DW_parameter_regime``, eq. ``k3_ival``) are
    checked when a model is built from it (ParameterError) and when a config is read (ConfigError).
    Glossary of the symbols: docs/numerics.md, docs/models.md §6.
    """

    L: float = param(0.1, symbol="L", ge=0, doc="elastic parameter (coefficient of Δβ)")
    kappa: float = param(0.2, symbol="κ", ge=0, doc="mean-curvature (bending) modulus")
    kappa_bar: float = param(0.2, symbol="κ̄", ge=0, doc="Gaussian-curvature modulus, 0 ≤ κ̄ ≤ κ")
    H0: float = param(0.0, symbol="H₀", doc="spontaneous curvature at the ordered state β = 2/3")
    H0_hat: float = param(0.0, symbol="Ĥ₀", doc="spontaneous curvature at the isotropic state β = 0")
    varpi: float = param(1.0, symbol="ϖ", doc="double-well depth (f(2/3) = −ϖ)")
    a_hat: float = param(0.0, symbol="â", doc="double-well parameter (â > 0: a minimum at β = 0)")


def lh_to_ldg(p: LHParams) -> dict[str, float]:
    """eq. material_parameter_relation: the polarised Landau–de Gennes coefficients of the LH energy."""
    k, kb, H0, Hh, ah, w = p.kappa, p.kappa_bar, p.H0, p.H0_hat, p.a_hat, p.varpi
    dH = H0 - Hh
    return {
        "A": 9 * k / 4 * Hh**2 + 2 * ah / 9,
        "B": 81 * k / 8 * dH * Hh - (2 * ah + 81 * w) / 2,
        "C": 81 * k / 8 * dH**2 + (4 * ah + 243 * w) / 4,
        "k1": 0.0,
        "k2": -9 * k / 2 * Hh,
        "k3": -81 * k / 8 * dH,
        "l0": 9 * k / 4,
        "l0_bar": 9 * kb / 4,
        "l1": 3 * p.L / 2,
    }


def check_lh(p: LHParams) -> None:
    """Raise ParameterError unless p lies in Table material_parameter (bounds, κ̄ ≤ κ), eq. DW_parameter_regime
    (its last "> 0" read as "≥ 0", docs/numerics.md I6) and eq. k3_ival."""
    check_bounds(p)
    if not p.kappa_bar <= p.kappa:
        raise ParameterError(f"0 <= kappa_bar <= kappa violated: kappa_bar = {p.kappa_bar:g}, kappa = {p.kappa:g}")
    dH = p.H0 - p.H0_hat
    lhs = 6 * p.varpi + 8 * p.a_hat / 81
    denom = 2 * p.kappa - p.kappa_bar
    rhs = p.kappa * p.kappa_bar / denom * dH**2 if denom > 0 else 0.0
    ldg = lh_to_ldg(p)
    if ldg["C"] == 0:  # the C = 0 case of the paper: H0 = H0_hat and a_hat = varpi = 0
        if not (dH == 0 and p.a_hat == 0 and p.varpi == 0):
            raise ParameterError("C = 0 requires H0 = H0_hat and a_hat = varpi = 0")
        return
    if not lhs > rhs:
        raise ParameterError("eq. DW_parameter_regime violated: 6*varpi + 8/81*a_hat > kappa*kappa_bar/(2*kappa - "
                             f"kappa_bar)*(H0 - H0_hat)^2 >= 0, here {lhs:.6g} > {rhs:.6g} is false")
    if p.kappa == 0:  # then κ̄ = 0 too, and the open interval of eq. k3_ival is empty
        raise ParameterError("kappa = 0 leaves eq. k3_ival (|k3| < 3/2*sqrt(C*(2*l0 - l0_bar)), both sides 0) "
                             "unsatisfiable: LH needs kappa > 0 unless H0 = H0_hat and a_hat = varpi = 0")
    bound = 1.5 * math.sqrt(max(ldg["C"] * (2 * ldg["l0"] - ldg["l0_bar"]), 0.0))
    if not abs(ldg["k3"]) < bound:
        raise ParameterError(f"eq. k3_ival violated: |k3| < 3/2*sqrt(C*(2*l0 - l0_bar)), here |{ldg['k3']:.6g}| < "
                             f"{bound:.6g} is false")


def lh_to_be_coefficients(a_hat: float, varpi: float) -> tuple[float, float, float]:
    """(a, b, c) of eq. consistency: a = 2â/27, b = −2â/3 − 27ϖ, c = 2â/9 + 27ϖ/2 (the double well as BE's
    thermotropic energy)."""
    return 2 * a_hat / 27, -2 * a_hat / 3 - 27 * varpi, 2 * a_hat / 9 + 27 * varpi / 2


def lh_well(p, H: float, K: float) -> EffectiveWell:
    """LH (eq. LH): f_{ϖ,â} as in eq. consistency plus 9/4 β² (κ/2 (H − u₀(β))² − κ̄K), u₀ = Ĥ0 + 3/2 ΔH β:
    a += 3κ/4 (H − Ĥ0)² − 3κ̄K/2, b += −27κ/4 (H − Ĥ0) ΔH, c += 9κ/4 ΔH², ΔH = H0 − Ĥ0."""
    a, b, c = lh_to_be_coefficients(p.a_hat, p.varpi)
    h, d = H - p.H0_hat, p.H0 - p.H0_hat
    return EffectiveWell(a + 0.75 * p.kappa * h**2 - 1.5 * p.kappa_bar * K, b - 6.75 * p.kappa * h * d,
                         c + 2.25 * p.kappa * d**2, p.L)


def double_well(beta, varpi: float, a_hat: float):
    """f_{ϖ,â}(β) = 9/4 β² (â/9 (2/3 − β)² − 3ϖ/2 β (4 − 9/2 β)) (eq. DW); works on numbers and CFs."""
    return 2.25 * beta**2 * (a_hat / 9 * (TWO_THIRDS - beta) ** 2 - 1.5 * varpi * beta * (4 - 4.5 * beta))


def lh_energy_density(beta, H, K, grad_beta_sq, p: LHParams) -> dict:
    """eq. LH by term: 3L/4 ‖∇β‖² + 9/4 β² (κ/2 (H − u₀(β))² − κ̄K) + f_{ϖ,â}(β), u₀ = Ĥ0 + 3/2 (H0 − Ĥ0) β.

    Works on numbers, numpy arrays and CoefficientFunctions (the diagnostics and the paper's figures)."""
    u0 = p.H0_hat + 1.5 * (p.H0 - p.H0_hat) * beta
    return {
        "elastic": 0.75 * p.L * grad_beta_sq,
        "bending": 2.25 * beta**2 * 0.5 * p.kappa * (H - u0) ** 2,
        "gaussian": -2.25 * p.kappa_bar * beta**2 * K,
        "double_well": double_well(beta, p.varpi, p.a_hat),
    }


class NematicViscous(Stress):
    """σ_NV = υ(1 + ξβ/2)² (P∇_C V + (P∇_C V)ᵀ) (Table quantities_full_R3_fluid; eq. NV_force_stress)."""

    label = "sigma_NV"
    dissipative = True

    def __init__(self, upsilon, xi):
        self.upsilon, self.xi = upsilon, xi

    def implicit(self, f: Fields):
        c = (1 + self.xi * f.beta / 2) ** 2 if self.xi else 1.0
        return self.upsilon * c * E(f.V, f.P), None


class MaterialImmobility(Stress):
    """δ η_IM^m = δ (9M/2) β² n(V) (Table quantities_full_R3_fluid; eq. IM_force_stress; δ = 0: Jaumann)."""

    label = "eta_IM^m"
    dissipative = True

    def __init__(self, M, delta):
        self.coef = 4.5 * M * delta

    def implicit(self, f: Fields):
        return None, (self.coef * f.beta**2 * n_of(f.V, f.nu) if self.coef else None)


class LH1(Stress):
    """σ_1 = −(3L/2) ∇β ⊗ ∇β (Table quantities_full_R3_fluid; eq. LH1_force_stress). Known (β = β^{n+1})."""

    label = "sigma_1"

    def __init__(self, L):
        self.L = L

    def explicit(self, f: Fields):
        gb = grad_s(f.beta)
        return (-1.5 * self.L * ngs.OuterProduct(gb, gb) if self.L else None), None


class LH0(Stress):
    """σ_0 = −(9κ/4) β² (H − u₀(β)) II,  η_0 = −(9κ/4) ∇(β² (H − u₀(β))),  u₀ = Ĥ0 + (3/2)(H0 − Ĥ0)β
    (Table quantities_full_R3_fluid; eqs. LH0_force_stress, LH0_force_stress_expanded; docs/numerics.md §2 row 0).

    Expanded: η_0 = −(9κ/4)[β²∇H + 2β(H − Ĥ0 − (9/4)ΔH0 β)∇β]; the H-linear parts are implicit in H^{n+1}.
    """

    label = "sigma_0, eta_0"

    def __init__(self, kappa, H0, H0_hat):
        self.kappa, self.H0, self.H0_hat = kappa, H0, H0_hat

    def implicit(self, f: Fields):
        k, b = 2.25 * self.kappa, f.beta
        gb = grad_s(b)
        return -k * b**2 * f.H * f.II, -k * (b**2 * grad_s(f.H) + 2 * b * f.H * gb)

    def explicit(self, f: Fields):
        k, b, dH = 2.25 * self.kappa, f.beta, self.H0 - self.H0_hat
        if self.H0 == 0 and self.H0_hat == 0:
            return None, None
        u0 = self.H0_hat + 1.5 * dH * b
        return k * b**2 * u0 * f.II, k * 2 * b * (self.H0_hat + 2.25 * dH * b) * grad_s(b)


class LHGaussian(Stress):
    """η_κ̄ = (9κ̄/2) β (H P − II) ∇β (Table quantities_full_R3_fluid; eq. LHbarkappa_stress)."""

    label = "eta_kappabar"

    def __init__(self, kappa_bar):
        self.kb = kappa_bar

    def implicit(self, f: Fields):
        return None, (4.5 * self.kb * f.beta * f.H * grad_s(f.beta) if self.kb else None)

    def explicit(self, f: Fields):
        return None, (-4.5 * self.kb * f.beta * (f.II * grad_s(f.beta)) if self.kb else None)


@register_model("lh")
class HydrodynamicSurfaceLandauHelfrich(OrderParameterModel):
    """Hydrodynamic surface Landau–Helfrich model for asymmetric bilayers (LH, paper eq. full_R3).

    Registered as ``"lh"``. It implements the strong equations of paper eq. ``full_R3`` with Tables
    ``quantities_full_R3_fluid`` and ``quantities_full_R3_mol``::

        ρ D_t V = Grad_C p̃ + Div_C(σ_NV + σ_1 + σ_0 + ν⊗(δη_IM^m + η_0 + η_κ̄)),   Div_C V = 0,
        (M + υξ²/2) β̇ = ω_1 + ω_0 + ω_κ̄ + ω_dw,

    with the stresses (docs/numerics.md §2, LH rows), u₀(β) = Ĥ₀ + (3/2)(H₀ − Ĥ₀)β::

        σ_NV = υ(1 + ξβ/2)² (P∇_C V + (P∇_C V)ᵀ)           eq. NV_force_stress
        σ_1 = −(3L/2) ∇β ⊗ ∇β                             eq. LH1_force_stress
        σ_0 = −(9κ/4) β² (H − u₀(β)) II                   eq. LH0_force_stress
        η_0 = −(9κ/4) ∇(β² (H − u₀(β)))                   eqs. LH0_force_stress(_expanded)
        η_IM^m = (9M/2) β² n(V)                           eq. IM_force_stress (δ = 0: Jaumann)
        η_κ̄ = (9κ̄/2) β (H P − II) ∇β                      eq. LHbarkappa_stress

    and the molecular forces ω_1 = L Δ_C β and ω_0 + ω_κ̄ + ω_dw = β g(β; H, K) (docs/numerics.md §4)::

        g = −(3κ/2)(H − Ĥ₀ − (3/2)ΔH₀ β)(H − Ĥ₀ − 3ΔH₀ β) + 3κ̄K − (2a + bβ + 3cβ²),

    ΔH₀ = H₀ − Ĥ₀, (a, b, c) the double well's (paper eq. ``consistency``).

    Parameters
    ----------
    params : LHParams
        ρ, υ, ξ, M, Φ (δ = 1 for the material model, else 0), L, κ, κ̄, H₀, Ĥ₀, ϖ, â.
    freeze_beta : bool, default False
        Skip the β-step: β stays β⁰ (from Python only; at β⁰ = 2/3 the model is NSH).

    Raises
    ------
    ParameterError
        If a parameter is outside its bounds or Table ``material_parameter`` (κ̄ ≤ κ), eq.
        ``DW_parameter_regime`` (its last "> 0" read as "≥ 0", docs/numerics.md I6) or eq. ``k3_ival`` fails
        (C = 0 requires H₀ = Ĥ₀ and â = ϖ = 0), or M + υξ²/2 ≤ 0 (the rate coefficient of the β equation).

    Notes
    -----
    The energy is that of paper eq. ``LH``, split by term: 3L/4 ‖∇β‖² + 9/4 β² (κ/2 (H − u₀(β))² − κ̄K) +
    f_{ϖ,â}(β), the double well of eq. ``DW``. Under eq. ``consistency`` it equals BE term by term
    (docs/numerics.md §10); with β frozen at 2/3 it is NSH (§7). The equations: docs/models.md §2.3.

    Examples
    --------
    >>> from lipidflow.models import HydrodynamicSurfaceLandauHelfrich, LHParams
    >>> model = HydrodynamicSurfaceLandauHelfrich(LHParams(H0=-1.77))
    >>> HydrodynamicSurfaceLandauHelfrich(LHParams(kappa_bar=0.3))
    Traceback (most recent call last):
    ...
    lipidflow.models.base.ParameterError: 0 <= kappa_bar <= kappa violated: kappa_bar = 0.3, kappa = 0.2
    """

    Params = LHParams

    @classmethod
    def check(cls, params: LHParams) -> None:
        check_lh(params)

    def stresses(self):
        p = self.params
        return [NematicViscous(p.upsilon, p.xi), LH1(p.L), LH0(p.kappa, p.H0, p.H0_hat),
                MaterialImmobility(p.M, p.delta), LHGaussian(p.kappa_bar)]

    def effective_well(self, H: float, K: float) -> EffectiveWell:
        """The double well of β at fixed curvature (H, K): :func:`lh_well`."""
        return lh_well(self.params, H, K)

    def molecular_g(self, beta, H, K):
        """The g of ω_0 + ω_κ̄ + ω_dw = β g(β; H, K) (Table quantities_full_R3_mol; docs/numerics.md §4).

        g = −(3κ/2)(H − Ĥ0 − (3/2)ΔH0 β)(H − Ĥ0 − 3ΔH0 β) + 3κ̄K − (2a + bβ + 3cβ²) with (a, b, c) of the
        double well (ω_dw = −(1/6)β(2/3 − β)(4â(1/3 − β) − 243ϖβ)).

        Parameters
        ----------
        beta, H, K : float or CoefficientFunction
            β (lagged in the Picard step), the mean curvature and the Gauss curvature, pointwise.

        Returns
        -------
        float or CoefficientFunction
            g.
        """
        p = self.params
        dH = p.H0 - p.H0_hat
        ah, w = p.a_hat, p.varpi
        a, b, c = lh_to_be_coefficients(ah, w)
        return (-1.5 * p.kappa * (H - p.H0_hat - 1.5 * dH * beta) * (H - p.H0_hat - 3 * dH * beta)
                + 3 * p.kappa_bar * K - (2 * a + b * beta + 3 * c * beta**2))

    def energy_densities(self, f: Fields):
        """Energy density of eq. LH: 3L/4 ‖∇β‖² + 9/4 β² (κ/2 (H − u₀(β))² − κ̄K) + f_{ϖ,â}(β), split by term.

        Parameters
        ----------
        f : Fields
            The fields at a quadrature point of Γ_h (β, H, K).

        Returns
        -------
        dict
            ``elastic``, ``bending``, ``gaussian`` and ``double_well`` (:func:`lh_energy_density`).
        """
        gb = grad_s(f.beta)
        return lh_energy_density(f.beta, f.H, f.K, ngs.InnerProduct(gb, gb), self.params)
