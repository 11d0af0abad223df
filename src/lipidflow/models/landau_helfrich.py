"""Hydrodynamic surface Landau–Helfrich model for asymmetric bilayers (paper eq. full_R3, Tables
quantities_full_R3_fluid and quantities_full_R3_mol; NUMERICS.md §2, §4)."""
from __future__ import annotations

import ngsolve as ngs

from ..discretization.surface_ops import E, grad_s, n_of
from .base import Fields, OrderParameterModel, Stress, register_model
from .parameters import LHParams, check_lh, double_well

__all__ = ["LHParams", "NematicViscous", "LH1", "LH0", "MaterialImmobility", "LHGaussian",
           "HydrodynamicSurfaceLandauHelfrich"]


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
    (Table quantities_full_R3_fluid; eqs. LH0_force_stress, LH0_force_stress_expanded; NUMERICS.md §2 row 0).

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
    """Hydrodynamic surface Landau–Helfrich model, eq. full_R3: ρ D_t V = Grad_C p̃ + Div_C(σ_NV + σ_1 + σ_0
    + ν⊗(δη_IM^m + η_0 + η_κ̄)), (M + υξ²/2) β̇ = ω_1 + ω_0 + ω_κ̄ + ω_dw, Div_C V = 0."""

    Params = LHParams

    def __init__(self, params: LHParams, freeze_beta: bool = False):
        check_lh(params)
        super().__init__(params)
        self.freeze_beta = freeze_beta

    def stresses(self):
        p = self.params
        return [NematicViscous(p.upsilon, p.xi), LH1(p.L), LH0(p.kappa, p.H0, p.H0_hat),
                MaterialImmobility(p.M, p.delta), LHGaussian(p.kappa_bar)]

    @property
    def L(self) -> float:
        return self.params.L

    def molecular_g(self, beta, H, K):
        """ω_0 + ω_κ̄ + ω_dw = β g(β; H, K) (Table quantities_full_R3_mol; NUMERICS.md §4):
        g = −(3κ/2)(H − Ĥ0 − (3/2)ΔH0 β)(H − Ĥ0 − 3ΔH0 β) + 3κ̄K − (2a + bβ + 3cβ²) with (a, b, c) of the
        double well (ω_dw = −(1/6)β(2/3 − β)(4â(1/3 − β) − 243ϖβ))."""
        p = self.params
        dH = p.H0 - p.H0_hat
        ah, w = p.a_hat, p.varpi
        a, b, c = 2 * ah / 27, -2 * ah / 3 - 27 * w, 2 * ah / 9 + 27 * w / 2
        return (-1.5 * p.kappa * (H - p.H0_hat - 1.5 * dH * beta) * (H - p.H0_hat - 3 * dH * beta)
                + 3 * p.kappa_bar * K - (2 * a + b * beta + 3 * c * beta**2))

    def energy_densities(self, f: Fields):
        """eq. LH: 3L/4 |∇β|² + 9/4 β² (κ/2 (H − u₀(β))² − κ̄K) + f_{ϖ,â}(β), split by term."""
        p, b = self.params, f.beta
        u0 = p.H0_hat + 1.5 * (p.H0 - p.H0_hat) * b
        gb = grad_s(b)
        return {
            "elastic": 0.75 * p.L * ngs.InnerProduct(gb, gb),
            "bending": 2.25 * b**2 * 0.5 * p.kappa * (f.H - u0) ** 2,
            "gaussian": -2.25 * p.kappa_bar * b**2 * f.K,
            "double_well": double_well(b, p.varpi, p.a_hat),
        }
