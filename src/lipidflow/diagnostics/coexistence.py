"""Lo/Ld coexistence of the BE and LH models: the effective double well on a surface of constant curvature (the
models' own, :mod:`lipidflow.models.wells`), its equal-depth condition, the interface scales (docs/lold.md;
validation/lold_parameters.py derives them) and the level of the domain diagnostics."""
from __future__ import annotations

import dataclasses
import math

from ..models.beris_edwards import be_well
from ..models.landau_helfrich import lh_well
from ..models.wells import EffectiveWell

__all__ = ["EffectiveWell", "sphere_curvatures", "be_well", "lh_well", "be_equal_depth", "lh_equal_depth_varpi",
           "domain_threshold"]


def sphere_curvatures(radius: float) -> tuple[float, float]:
    """(H, K) = (−2/R, 1/R²) with the outward normal (docs/numerics.md §0)."""
    return -2.0 / radius, 1.0 / radius**2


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


def domain_threshold(field, area: float) -> float:
    """The level separating Lo from Ld in the domain diagnostics of ``field`` (a
    :class:`~lipidflow.models.base.ScalarField` with ``domains``) on a surface of area ``area``: the field's level
    (for β the midpoint β_o/2 of the model's effective well) on the sphere of that area."""
    return field.domains(*sphere_curvatures(math.sqrt(area / (4 * math.pi))))
