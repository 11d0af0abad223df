"""Lo/Ld coexistence of the BE and LH models: the effective double well on a surface of constant curvature,
its equal-depth condition and the interface scales (docs/lold.md; validation/lold_parameters.py derives them)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..models.landau_helfrich import lh_to_be_coefficients

__all__ = ["EffectiveWell", "sphere_curvatures", "be_well", "lh_well", "be_equal_depth", "lh_equal_depth_varpi",
           "domain_threshold"]


@dataclass(frozen=True)
class EffectiveWell:
    """f(β) = 3a/2 β² + b/2 β³ + 9c/8 β⁴ with gradient energy 3L/4 ‖∇β‖² (docs/lold.md §1–§3).

    (a, b, c) are the thermotropic coefficients shifted by the curvature terms at fixed H, K (:func:`be_well`,
    :func:`lh_well`). β = 0 (Ld) is always critical; for c > 0, b < 0 and 0 < b² − 24ac the other minimum is
    β_o = (−b + √(b² − 24ac))/(6c) (Lo) and the barrier top β_m = (−b − √(b² − 24ac))/(6c)."""

    a: float
    b: float
    c: float
    L: float

    def __call__(self, beta):
        return 1.5 * self.a * beta**2 + 0.5 * self.b * beta**3 + 1.125 * self.c * beta**4

    @property
    def has_two_minima(self) -> bool:
        return self.c > 0 and self.a > 0 and self.b < 0 and self.b**2 > 24 * self.a * self.c

    def _roots(self):
        if not self.has_two_minima:
            raise ValueError(f"no Lo/Ld double well (needs c > 0, a > 0, b < 0, b² > 24ac): a = {self.a:g}, "
                             f"b = {self.b:g}, c = {self.c:g}")
        r = math.sqrt(self.b**2 - 24 * self.a * self.c)
        return (-self.b + r) / (6 * self.c), (-self.b - r) / (6 * self.c)

    @property
    def beta_o(self) -> float:
        """The ordered (Lo) minimum."""
        return self._roots()[0]

    @property
    def beta_max(self) -> float:
        """The barrier top between β = 0 and β_o."""
        return self._roots()[1]

    @property
    def threshold(self) -> float:
        """Midpoint β_o/2 of the two minima (the level for :func:`~lipidflow.diagnostics.domains.domain_stats`)."""
        return 0.5 * self.beta_o

    @property
    def depth_difference(self) -> float:
        """ΔW = f(β_o) − f(0): < 0 when Lo is the deeper well."""
        return float(self(self.beta_o))

    @property
    def equal_depth_residual(self) -> float:
        """(b² − 27ac)/b²: zero exactly at equal depth, > 0 when Lo is deeper."""
        return (self.b**2 - 27 * self.a * self.c) / self.b**2

    @property
    def barrier(self) -> float:
        """f(β_m) − max(f(0), f(β_o)); 9cβ_o⁴/128 at equal depth."""
        return float(self(self.beta_max)) - max(0.0, self.depth_difference)

    @property
    def width(self) -> float:
        """w of the equal-depth profile β = β_o/2 (1 + tanh(s/w)): w = (2/β_o) √(2L/(3c))."""
        return 2 / self.beta_o * math.sqrt(2 * self.L / (3 * self.c))

    @property
    def line_tension(self) -> float:
        """σ = ∫ 3L/2 β'² ds = √(27Lc/8) β_o³/6 (equal depth; the excess energy per length)."""
        return math.sqrt(27 * self.L * self.c / 8) * self.beta_o**3 / 6


def sphere_curvatures(radius: float) -> tuple[float, float]:
    """(H, K) = (−2/R, 1/R²) with the outward normal (docs/numerics.md §0)."""
    return -2.0 / radius, 1.0 / radius**2


def be_well(p, H: float, K: float) -> EffectiveWell:
    """BE (eq. BE_R3): the bending terms 9L/4 (H² − 2K) β² add 3L/2 (H² − 2K) to a."""
    return EffectiveWell(p.a + 1.5 * p.L * (H**2 - 2 * K), p.b, p.c, p.L)


def lh_well(p, H: float, K: float) -> EffectiveWell:
    """LH (eq. LH): f_{ϖ,â} as in eq. consistency plus 9/4 β² (κ/2 (H − u₀(β))² − κ̄K), u₀ = Ĥ0 + 3/2 ΔH β:
    a += 3κ/4 (H − Ĥ0)² − 3κ̄K/2, b += −27κ/4 (H − Ĥ0) ΔH, c += 9κ/4 ΔH², ΔH = H0 − Ĥ0."""
    a, b, c = lh_to_be_coefficients(p.a_hat, p.varpi)
    h, d = H - p.H0_hat, p.H0 - p.H0_hat
    return EffectiveWell(a + 0.75 * p.kappa * h**2 - 1.5 * p.kappa_bar * K, b - 6.75 * p.kappa * h * d,
                         c + 2.25 * p.kappa * d**2, p.L)


def be_equal_depth(L: float, c: float, beta_o: float = 2.0 / 3.0, H: float = -2.0, K: float = 1.0):
    """(a, b, c) with equal minima at β = 0 and β_o at fixed (H, K) (default: the unit sphere):
    b = −9cβ_o/2, a = 3cβ_o²/4 − 3L/2 (H² − 2K), i.e. b² = 27 (a + 3L/2 (H² − 2K)) c."""
    return 0.75 * c * beta_o**2 - 1.5 * L * (H**2 - 2 * K), -4.5 * c * beta_o, c


def lh_equal_depth_varpi(p, H: float, K: float) -> float:
    """ϖ giving equal depths of the LH effective well at fixed (H, K), the other parameters of p kept.

    The condition b² = 27ac of :func:`lh_well` is quadratic in ϖ; of the roots with a two-minimum well the one
    with β_o closest to 2/3 is returned."""
    w0 = lh_well(dataclasses.replace(p, varpi=0.0), H, K)
    a, b0, c0 = w0.a, w0.b, w0.c                      # b = b0 − 27ϖ, c = c0 + 27ϖ/2, a independent of ϖ
    A, B, C = 729.0, -(54 * b0 + 364.5 * a), b0**2 - 27 * a * c0
    disc = B * B - 4 * A * C
    if disc < 0:
        raise ValueError("no real varpi gives equal depths for these parameters")
    best = None
    for varpi in ((-B + math.sqrt(disc)) / (2 * A), (-B - math.sqrt(disc)) / (2 * A)):
        w = EffectiveWell(a, b0 - 27 * varpi, c0 + 13.5 * varpi, p.L)
        if w.has_two_minima and (best is None or abs(w.beta_o - 2 / 3) < abs(best[1] - 2 / 3)):
            best = (varpi, w.beta_o)
    if best is None:
        raise ValueError("no equal-depth root of varpi has a Lo/Ld double well (a > 0 needed)")
    return best[0]


def domain_threshold(model, area: float) -> float:
    """The β level separating Lo from Ld for the domain diagnostics: the midpoint β_o/2 of the effective well of
    ``model`` (BE or LH) on the sphere of area ``area``, or 1/3 (half the ordered 2/3) when that well has no
    second minimum."""
    H, K = sphere_curvatures(math.sqrt(area / (4 * math.pi)))
    well = {"be": be_well, "lh": lh_well}.get(model.name)
    if well is None:
        return 1.0 / 3.0
    w = well(model.params, H, K)
    return w.threshold if w.has_two_minima else 1.0 / 3.0
