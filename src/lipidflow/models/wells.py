"""The effective double well of an order-parameter model at fixed curvature: its homogeneous energy density as a
quartic in β, whose two minima are the Lo and Ld phases (docs/lold.md §1–§3). Each model builds its own
(:meth:`~lipidflow.models.base.OrderParameterModel.effective_well`); :mod:`lipidflow.diagnostics.coexistence`
analyses them."""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["EffectiveWell"]


@dataclass(frozen=True)
class EffectiveWell:
    """f(β) = 3a/2 β² + b/2 β³ + 9c/8 β⁴ with gradient energy 3L/4 ‖∇β‖² (docs/lold.md §1–§3).

    (a, b, c) are the thermotropic coefficients shifted by the curvature terms at fixed H, K (BE:
    :func:`~lipidflow.models.beris_edwards.be_well`, LH: :func:`~lipidflow.models.landau_helfrich.lh_well`).
    β = 0 (Ld) is always critical; for c > 0, b < 0 and 0 < b² − 24ac the other minimum is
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
