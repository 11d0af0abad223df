"""Surface Navier–Stokes–Helfrich model (paper eq. H_R3 / H_cov; docs/numerics.md §2 rows "H (NSH)", "IM (NSH)").

Its viscous and immobility stresses are the LH ones at β ≡ 2/3 (one stress code): σ_NV = υ(1 + ξ/3)² E(V) and
η_IM = δ (9M/2)(2/3)² n(V) = δ 2M n(V)."""
from __future__ import annotations

from dataclasses import dataclass

from ..discretization.surface_ops import grad_s
from .base import Fields, FluidParams, Model, Stress, param
from .landau_helfrich import MaterialImmobility, NematicViscous
from .registry import register_model

__all__ = ["NSHParams", "HelfrichBending", "SurfaceNavierStokesHelfrich"]


@dataclass(frozen=True)
class NSHParams(FluidParams):
    """Parameters of eq. H_R3: the fluid ones plus the bending rigidity κ and the spontaneous curvature H0."""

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
    """Surface Navier–Stokes–Helfrich model, eq. H_R3: ρ D_t V = Grad_C p̃ + Div_C(σ_NV + σ_H + ν⊗(η_H + η_IM)),
    Div_C V = 0."""

    Params = NSHParams

    def stresses(self):
        p = self.params
        return [NematicViscous(p.upsilon, p.xi), MaterialImmobility(p.M, p.delta), HelfrichBending(p.kappa, p.H0)]

    def energy_densities(self, f: Fields):
        """Helfrich energy density κ/2 (H − H0)² (eq. H_R3's potential; constants −κ̄K, −ϖ dropped)."""
        return {"bending": 0.5 * self.params.kappa * (f.H - self.params.H0) ** 2}
