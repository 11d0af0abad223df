"""Surface Beris–Edwards model for symmetric bilayers (paper eq. BE_R3), implemented from its own stress and
molecular force (not through the LH parameter map), so that the BE ≡ LH consistency test is meaningful."""
from __future__ import annotations

from dataclasses import dataclass

import ngsolve as ngs

from ..discretization.surface_ops import grad_s
from .base import Fields, FluidParams, OrderParameterModel, ParameterError, Stress, check_bounds, document_params, param
from .landau_helfrich import MaterialImmobility, NematicViscous
from .registry import register_model
from .wells import EffectiveWell

__all__ = ["BEParams", "check_be", "be_well", "BEElastic", "SurfaceBerisEdwards"]


@document_params
@dataclass(frozen=True)
class BEParams(FluidParams):
    """BE material parameters (eq. BE_R3): elastic L and thermotropic a, b, c, plus the fluid ones.


    Notes
    -----
    Each field is declared once, with :func:`~lipidflow.models.base.param` (symbol, bounds, default, doc); the
    ``[model]`` keys of ``name = "be"`` are derived from them. The dataclass itself checks nothing: the
    bounds and the bounded-below thermotropic energy (``check_be``) are checked when a model is built from it
    (ParameterError) and when a config is read (ConfigError). Glossary of the symbols: docs/numerics.md,
    docs/models.md §6.
    """

    L: float = param(0.1, symbol="L", ge=0, doc="elastic parameter (coefficient of Δβ)")
    a: float = param(0.0, symbol="a", doc="thermotropic coefficient of 3a/2 β²")
    b: float = param(-27.0, symbol="b", doc="thermotropic coefficient of b/2 β³")
    c: float = param(13.5, symbol="c", doc="thermotropic coefficient of 9c/8 β⁴ (c > 0: bounded below)")


def check_be(p: BEParams) -> None:
    """Raise ParameterError unless the bounds hold and the thermotropic energy 3a/2 β² + b/2 β³ + 9c/8 β⁴ is
    bounded below."""
    check_bounds(p)
    if not (p.c > 0 or (p.c == 0 and p.b == 0 and p.a >= 0)):
        raise ParameterError(f"bounded-below thermotropic energy needs c > 0 (or c = b = 0, a >= 0): a = {p.a:g}, "
                             f"b = {p.b:g}, c = {p.c:g}")


def be_well(p, H: float, K: float) -> EffectiveWell:
    """BE (eq. BE_R3): the bending terms 9L/4 (H² − 2K) β² add 3L/2 (H² − 2K) to a."""
    return EffectiveWell(p.a + 1.5 * p.L * (H**2 - 2 * K), p.b, p.c, p.L)


class BEElastic(Stress):
    """Elastic part of tΣ in eq. BE_R3: σ = −(3L/2)(∇β⊗∇β + 3β² H II), η = −(9L/2) β (β∇H + 2 II∇β)
    (docs/numerics.md §2 row BE-el). H-linear parts implicit in H^{n+1}, the rest known."""

    label = "sigma_BE, eta_BE"

    def __init__(self, L):
        self.L = L

    def implicit(self, f: Fields):
        L, b = self.L, f.beta
        return -4.5 * L * b**2 * f.H * f.II, -4.5 * L * b**2 * grad_s(f.H)

    def explicit(self, f: Fields):
        L, b = self.L, f.beta
        gb = grad_s(b)
        return -1.5 * L * ngs.OuterProduct(gb, gb), -9 * L * b * (f.II * gb)


@register_model("be")
class SurfaceBerisEdwards(OrderParameterModel):
    """Surface Beris–Edwards model for symmetric bilayers (BE, paper eq. BE_R3), with the scalar order β.

    Registered as ``"be"``. It implements the strong equations of paper eq. ``BE_R3``::

        ρ(∂_t V + ∇_C V (V − V_o)) = Grad_C p̃ + Div_C Σ̃,   Div_C V = 0,
        (M + υξ²/2) β̇ = L(Δβ − 3β(H² − 2K)) − (2a + bβ + 3cβ²)β,   β̇ = ∂_t β + ∇β·(V − V_o),

    with Σ̃ = σ_NV + σ_BE + ν⊗(η_BE + δ η_IM) (docs/numerics.md §2, rows "NV", "BE-el", "IM")::

        σ_NV = υ(1 + ξβ/2)² E(V)
        σ_BE = −(3L/2)(∇β⊗∇β + 3β² H II),   η_BE = −(9L/2) β (β∇H + 2 II∇β)
        η_IM = (9M/2) β² n(V)

    Parameters
    ----------
    params : BEParams
        ρ, υ, ξ, M, Φ (δ = 1 for the material model, else 0), L, a, b, c.
    freeze_beta : bool, default False
        Skip the β-step: β stays β⁰ (from Python only).

    Raises
    ------
    ParameterError
        If a parameter is outside its bounds, the thermotropic energy 3a/2 β² + b/2 β³ + 9c/8 β⁴ is not
        bounded below (it needs c > 0, or c = b = 0 and a ≥ 0), or M + υξ²/2 ≤ 0 (the rate coefficient of
        the β equation).

    Notes
    -----
    Implemented from its own stress and molecular force, not through the LH parameter map, so that the
    BE ≡ LH consistency test is meaningful (docs/numerics.md §10). In the stresses the H-linear parts are
    implicit in H^{n+1}, the rest known. The molecular force is L Δβ + β g with
    g = −3L(H² − 2K) − (2a + bβ + 3cβ²) (paper eq. ``BE_mol``; the β-step of docs/numerics.md §4). The energy
    is U_EL + U_TH, density 3L/4 (‖∇β‖² + 3H²β² − 6Kβ²) + 3a/2 β² + b/2 β³ + 9c/8 β⁴ (docs/numerics.md §8);
    κ = 2L (paper eq. ``consistency``), so that U_H = ∫ L H² as in Fig. results. The equations:
    docs/models.md §2.2.

    Examples
    --------
    >>> from lipidflow.models import BEParams, SurfaceBerisEdwards
    >>> model = SurfaceBerisEdwards(BEParams(L=0.1, a=0.0, b=-27.0, c=13.5))
    >>> model.helfrich_kappa
    0.2
    """

    Params = BEParams

    @classmethod
    def check(cls, params: BEParams) -> None:
        check_be(params)

    def stresses(self):
        p = self.params
        return [NematicViscous(p.upsilon, p.xi), BEElastic(p.L), MaterialImmobility(p.M, p.delta)]

    @property
    def helfrich_kappa(self) -> float:
        """κ = 2L (eq. consistency), so that U_H = ∫ L H² as in Fig. results."""
        return 2 * self.params.L

    def effective_well(self, H: float, K: float) -> EffectiveWell:
        """The double well of β at fixed curvature (H, K): :func:`be_well`."""
        return be_well(self.params, H, K)

    def molecular_g(self, beta, H, K):
        """Non-Laplacian molecular force of eq. BE_mol divided by β: −3L(H² − 2K) − (2a + bβ + 3cβ²).

        Parameters
        ----------
        beta, H, K : float or CoefficientFunction
            β (lagged in the Picard step), the mean curvature and the Gauss curvature, pointwise.

        Returns
        -------
        float or CoefficientFunction
            g in the molecular force L Δβ + β g(β; H, K).
        """
        p = self.params
        return -3 * p.L * (H**2 - 2 * K) - (2 * p.a + p.b * beta + 3 * p.c * beta**2)

    def energy_densities(self, f: Fields):
        """U_EL + U_TH (docs/numerics.md §8): 3L/4 (‖∇β‖² + 3H²β² − 6Kβ²) + 3a/2 β² + b/2 β³ + 9c/8 β⁴.

        Parameters
        ----------
        f : Fields
            The fields at a quadrature point of Γ_h (β, H, K).

        Returns
        -------
        dict
            The densities by term, CoefficientFunctions: ``elastic`` 3L/4 ‖∇β‖², ``bending`` 9L/4 H²β²,
            ``gaussian`` −9L/2 Kβ², ``thermotropic`` 3a/2 β² + b/2 β³ + 9c/8 β⁴.
        """
        p, b = self.params, f.beta
        gb = grad_s(b)
        return {
            "elastic": 0.75 * p.L * ngs.InnerProduct(gb, gb),
            "bending": 2.25 * p.L * f.H**2 * b**2,
            "gaussian": -4.5 * p.L * f.K * b**2,
            "thermotropic": 1.5 * p.a * b**2 + 0.5 * p.b * b**3 + 1.125 * p.c * b**4,
        }
