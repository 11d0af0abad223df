"""Surface Navier–Stokes–Helfrich model (paper eq. H_R3 / H_cov; docs/numerics.md §2 rows "H (NSH)", "IM (NSH)").

Its viscous and immobility stresses are the LH ones at β ≡ 2/3 (one stress code): σ_NV = υ(1 + ξ/3)² E(V) and
η_IM = δ (9M/2)(2/3)² n(V) = δ 2M n(V)."""
from __future__ import annotations

from dataclasses import dataclass

from ..discretization.surface_ops import grad_s
from .base import Fields, FluidParams, Model, Stress, document_params, param
from .landau_helfrich import MaterialImmobility, NematicViscous
from .registry import register_model

__all__ = ["NSHParams", "HelfrichBending", "SurfaceNavierStokesHelfrich"]


@document_params
@dataclass(frozen=True)
class NSHParams(FluidParams):
    """Parameters of eq. H_R3: the fluid ones plus the bending rigidity κ and the spontaneous curvature H0.


    Notes
    -----
    Each field is declared once, with :func:`~lipidflow.models.base.param` (symbol, bounds, default, doc); the
    ``[model]`` keys of ``name = "nsh"`` are derived from them. The dataclass itself checks nothing: the
    bounds are checked when a model is built from it (ParameterError) and when a config is read
    (ConfigError). NSH uses ξ only through υ̃ = υ(1 + ξ/3)² and M only in the material immobility stress.
    Glossary of the symbols: docs/numerics.md, docs/models.md §6.

    Examples
    --------
    >>> NSHParams(kappa=0.2, H0=-1.77).upsilon_tilde
    1.0
    """

    kappa: float = param(0.2, symbol="κ", gt=0, doc="bending rigidity")
    H0: float = param(0.0, symbol="H₀", doc="spontaneous curvature (a sphere of radius R has H = −2/R)")

    @property
    def upsilon_tilde(self) -> float:
        """υ̃ = υ(1 + ξ/3)² (eq. H_R3; = υ(1 + ξβ/2)² at β = 2/3)."""
        return self.upsilon * (1.0 + self.xi / 3.0) ** 2


class HelfrichBending(Stress):
    """σ_H = −κ(H − H0) II,  η_H = −κ∇H (eq. H_R3 bending stress; docs/numerics.md §2 row "H (NSH)").

    H is the FE mean curvature H^{n+1} (implicit, tied to X^{n+1} by the curvature equation);
    II is the explicit shape operator of Γ_h^n (docs/numerics.md §3.1 for why H must be implicit).
    """

    label = "sigma_H, eta_H"

    def __init__(self, kappa, H0):
        self.kappa, self.H0 = kappa, H0

    def implicit(self, f: Fields):
        return -self.kappa * f.H * f.II, -self.kappa * grad_s(f.H)

    def explicit(self, f: Fields):
        return (self.kappa * self.H0 * f.II if self.H0 else None), None


@register_model("nsh")
class SurfaceNavierStokesHelfrich(Model):
    """Surface Navier–Stokes–Helfrich model (NSH, paper eq. H_R3): a fluid membrane with Helfrich bending.

    Registered as ``"nsh"``. A fully ordered bilayer (β ≡ 2/3) with spontaneous curvature H₀; it implements the
    strong equations of paper eq. ``H_R3``::

        ρ D_t V = Grad_C p̃ + Div_C(σ_NV + σ_H + ν⊗(η_H + η_IM)),   Div_C V = 0,

    with the stresses (docs/numerics.md §2, rows "NV", "IM (NSH)", "H (NSH)")::

        σ_NV = υ̃ E(V),  υ̃ = υ(1 + ξ/3)²        η_IM = δ (9M/2)(2/3)² n(V) = δ 2M n(V)
        σ_H = −κ(H − H₀) II                   η_H = −κ∇H

    Parameters
    ----------
    params : NSHParams
        ρ, υ, ξ, M, Φ (δ = 1 for the material model, else 0), κ, H₀.

    Raises
    ------
    ParameterError
        If a parameter is outside its bounds (e.g. κ ≤ 0). NSH has no cross-parameter check.

    Notes
    -----
    σ_NV and η_IM are the LH stresses at β ≡ 2/3 (one stress code). H is the FE mean curvature H^{n+1}
    (implicit, tied to X^{n+1} by the curvature equation); II is the explicit shape operator of Γ_h^n
    (docs/numerics.md §3.1 for why H must be implicit). The energy is the Helfrich energy, density
    κ/2 (H − H₀)² (paper eq. ``H_R3``'s potential; the constants −κ̄K, −ϖ of the LH limit are dropped); the
    plotted U_H uses κ (``helfrich_kappa``). The equations: docs/models.md §2.1.

    Examples
    --------
    >>> from lipidflow.models import NSHParams, SurfaceNavierStokesHelfrich
    >>> model = SurfaceNavierStokesHelfrich(NSHParams(kappa=0.2, H0=-1.77))
    >>> model.name
    'nsh'
    """

    Params = NSHParams

    def stresses(self):
        p = self.params
        return [NematicViscous(p.upsilon, p.xi), MaterialImmobility(p.M, p.delta), HelfrichBending(p.kappa, p.H0)]

    def energy_densities(self, f: Fields):
        """Helfrich energy density κ/2 (H − H0)² (eq. H_R3's potential; constants −κ̄K, −ϖ dropped).

        Parameters
        ----------
        f : Fields
            The fields at a quadrature point of Γ_h (H the FE mean curvature).

        Returns
        -------
        dict
            ``{"bending": κ/2 (H − H0)²}``, a CoefficientFunction.
        """
        return {"bending": 0.5 * self.params.kappa * (f.H - self.params.H0) ** 2}
