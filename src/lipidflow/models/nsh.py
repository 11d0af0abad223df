"""Surface Navier–Stokes–Helfrich model (paper eq. H_R3 / H_cov; NUMERICS.md §2 rows "H (NSH)", "IM (NSH)")."""
from __future__ import annotations

from dataclasses import dataclass

import ngsolve as ngs

from ..discretization.surface_ops import E, grad_s, n_of
from .base import Fields, Model, Stress, register_model
from .parameters import _Fluid

__all__ = ["NSHParams", "Viscous", "Immobility", "HelfrichBending", "SurfaceNavierStokesHelfrich"]


@dataclass(frozen=True)
class NSHParams(_Fluid):
    """Parameters of eq. H_R3: the fluid ones (ρ, υ, ξ, M, Φ: see ``parameters._Fluid``; ρ = 0 is the Stokes
    limit, ν̃ = υ(1 + ξ/3)² the effective viscosity) plus κ, the bending rigidity, and H0, the spontaneous
    curvature."""

    kappa: float = 0.2
    H0: float = 0.0

    @property
    def upsilon_tilde(self) -> float:
        """ν̃ = υ(1 + ξ/3)² (eq. H_R3; = υ(1 + ξβ/2)² at β = 2/3)."""
        return self.upsilon * (1.0 + self.xi / 3.0) ** 2


class Viscous(Stress):
    """σ_NV = ν̃ E(V) (eq. H_R3 viscous stress; NUMERICS.md §2 row NV at β = 2/3)."""

    label = "sigma_NV"
    dissipative = True

    def __init__(self, upsilon):
        self.upsilon = upsilon

    def implicit(self, f: Fields):
        return self.upsilon * E(f.V, f.P), None


class Immobility(Stress):
    """η_IM = δ 2M n(V) (material immobility of eq. H_R3; zero in the Jaumann model)."""

    label = "eta_IM"
    dissipative = True

    def __init__(self, M, delta):
        self.coef = 2.0 * M * delta

    def implicit(self, f: Fields):
        return None, (self.coef * n_of(f.V, f.nu) if self.coef else None)


class HelfrichBending(Stress):
    """σ_H = −κ(H − H0) II,  η_H = −κ∇H (eq. H_R3 bending stress; NUMERICS.md §2 row "H (NSH)").

    H is the FE mean curvature H^{n+1} (implicit, tied to X^{n+1} by the curvature equation);
    II is the explicit shape operator of Γ_h^n (NUMERICS.md §3.1 for why H must be implicit).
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
        return [Viscous(p.upsilon_tilde), Immobility(p.M, p.delta), HelfrichBending(p.kappa, p.H0)]

    def energy_densities(self, f: Fields):
        """Helfrich energy density κ/2 (H − H0)² (eq. H_R3's potential; constants −κ̄K, −ϖ dropped)."""
        return {"bending": 0.5 * self.params.kappa * (f.H - self.params.H0) ** 2}
