"""Material parameters of the LH and BE models: domains, regimes and the parameter maps.

Paper: Table material_parameter, eq. DW_parameter_regime (with its last "> 0" read as "≥ 0", NUMERICS.md I6),
eq. k3_ival, eq. material_parameter_relation (LH → polarised Landau–de Gennes), eq. consistency (LH ↔ BE).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Literal

import numpy as np

__all__ = ["ParameterError", "LHParams", "BEParams", "check_lh", "check_be", "lh_to_ldg", "lh_to_be",
           "be_to_lh", "double_well", "lh_to_be_coefficients"]

TWO_THIRDS = 2.0 / 3.0


class ParameterError(ValueError):
    """A parameter set outside its admissible regime; the message prints the inequality and the numbers."""


@dataclass(frozen=True)
class _Fluid:
    rho: float = 1.0
    upsilon: float = 1.0
    xi: float = 0.0
    M: float = 1.0
    immobility: Literal["jaumann", "material"] = "jaumann"

    @property
    def delta(self) -> int:
        """δ^Φ_m: 1 for the material model (Φ = m), 0 for the Jaumann model (Φ = J)."""
        return 1 if self.immobility == "material" else 0

    @property
    def m_beta(self) -> float:
        """Prefactor of the molecular equation, M + υξ²/2 (eq. BE_mol, full_R3_mol)."""
        return self.M + self.upsilon * self.xi**2 / 2


@dataclass(frozen=True)
class LHParams(_Fluid):
    """Seven LH material parameters (Table material_parameter) plus the fluid ones.

    L : elastic parameter. kappa, kappa_bar : mean/Gaussian curvature moduli κ, κ̄. H0, H0_hat : spontaneous
    curvature at the ordered / isotropic state. varpi, a_hat : double-well parameters ϖ, â.
    """

    L: float = 0.1
    kappa: float = 0.2
    kappa_bar: float = 0.2
    H0: float = 0.0
    H0_hat: float = 0.0
    varpi: float = 1.0
    a_hat: float = 0.0


@dataclass(frozen=True)
class BEParams(_Fluid):
    """BE material parameters (eq. BE_R3): elastic L and thermotropic a, b, c."""

    L: float = 0.1
    a: float = 0.0
    b: float = -27.0
    c: float = 13.5


def _fail(what: str) -> None:
    raise ParameterError(what)


def _check_fluid(p: _Fluid) -> None:
    if not p.upsilon >= 0:
        _fail(f"upsilon >= 0 violated: upsilon = {p.upsilon:g}")
    if not p.M >= 0:
        _fail(f"M >= 0 violated: M = {p.M:g}")
    if not p.rho >= 0:
        _fail(f"rho >= 0 violated: rho = {p.rho:g}")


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
    """Raise ParameterError unless p lies in Table material_parameter, eq. DW_parameter_regime and eq. k3_ival."""
    _check_fluid(p)
    if not p.L >= 0:
        _fail(f"L >= 0 violated: L = {p.L:g}")
    if not p.kappa >= 0:
        _fail(f"kappa >= 0 violated: kappa = {p.kappa:g}")
    if not 0 <= p.kappa_bar <= p.kappa:
        _fail(f"0 <= kappa_bar <= kappa violated: kappa_bar = {p.kappa_bar:g}, kappa = {p.kappa:g}")
    dH = p.H0 - p.H0_hat
    lhs = 6 * p.varpi + 8 * p.a_hat / 81
    denom = 2 * p.kappa - p.kappa_bar
    rhs = p.kappa * p.kappa_bar / denom * dH**2 if denom > 0 else 0.0
    ldg = lh_to_ldg(p)
    if ldg["C"] == 0:  # the C = 0 case of the paper: H0 = H0_hat and a_hat = varpi = 0
        if not (dH == 0 and p.a_hat == 0 and p.varpi == 0):
            _fail("C = 0 requires H0 = H0_hat and a_hat = varpi = 0")
        return
    if not lhs > rhs:
        _fail("eq. DW_parameter_regime violated: 6*varpi + 8/81*a_hat > kappa*kappa_bar/(2*kappa - kappa_bar)"
              f"*(H0 - H0_hat)^2 >= 0, here {lhs:.6g} > {rhs:.6g} is false")
    bound = 1.5 * math.sqrt(max(ldg["C"] * (2 * ldg["l0"] - ldg["l0_bar"]), 0.0))
    if not abs(ldg["k3"]) < bound:
        _fail(f"eq. k3_ival violated: |k3| < 3/2*sqrt(C*(2*l0 - l0_bar)), here |{ldg['k3']:.6g}| < {bound:.6g} is false")


def check_be(p: BEParams) -> None:
    """Raise ParameterError unless L ≥ 0 and the thermotropic energy 3a/2 β² + b/2 β³ + 9c/8 β⁴ is bounded below."""
    _check_fluid(p)
    if not p.L >= 0:
        _fail(f"L >= 0 violated: L = {p.L:g}")
    if not (p.c > 0 or (p.c == 0 and p.b == 0 and p.a >= 0)):
        _fail(f"bounded-below thermotropic energy needs c > 0 (or c = b = 0, a >= 0): a = {p.a:g}, b = {p.b:g}, "
              f"c = {p.c:g}")


def lh_to_be_coefficients(a_hat: float, varpi: float) -> tuple[float, float, float]:
    """(a, b, c) of eq. consistency: a = 2â/27, b = −2â/3 − 27ϖ, c = 2â/9 + 27ϖ/2."""
    return 2 * a_hat / 27, -2 * a_hat / 3 - 27 * varpi, 2 * a_hat / 9 + 27 * varpi / 2


def lh_to_be(p: LHParams) -> BEParams:
    """eq. consistency: LH → BE; requires H0 = Ĥ0 = 0 and κ = κ̄ = 2L."""
    if not (p.H0 == 0 and p.H0_hat == 0 and p.kappa == p.kappa_bar == 2 * p.L):
        _fail("eq. consistency needs H0 = H0_hat = 0 and kappa = kappa_bar = 2L: "
              f"H0 = {p.H0:g}, H0_hat = {p.H0_hat:g}, kappa = {p.kappa:g}, kappa_bar = {p.kappa_bar:g}, L = {p.L:g}")
    a, b, c = lh_to_be_coefficients(p.a_hat, p.varpi)
    fluid = {k: getattr(p, k) for k in ("rho", "upsilon", "xi", "M", "immobility")}
    return BEParams(**fluid, L=p.L, a=a, b=b, c=c)


def be_to_lh(p: BEParams, rtol: float = 1e-12) -> LHParams:
    """Inverse of eq. consistency, defined iff 3a + b + 2c = 0: â = 27a/2, ϖ = −(b + 9a)/27, κ = κ̄ = 2L."""
    scale = max(abs(p.a), abs(p.b), abs(p.c), 1e-300)
    if abs(3 * p.a + p.b + 2 * p.c) > rtol * scale:
        _fail(f"BE -> LH needs 3a + b + 2c = 0 (critical point at beta = 2/3): 3a + b + 2c = "
              f"{3 * p.a + p.b + 2 * p.c:.6g}")
    fluid = {k: getattr(p, k) for k in ("rho", "upsilon", "xi", "M", "immobility")}
    return LHParams(**fluid, L=p.L, kappa=2 * p.L, kappa_bar=2 * p.L, H0=0.0, H0_hat=0.0,
                    varpi=-(p.b + 9 * p.a) / 27, a_hat=27 * p.a / 2)


def double_well(beta, varpi: float, a_hat: float):
    """f_{ϖ,â}(β) = 9/4 β² (â/9 (2/3 − β)² − 3ϖ/2 β (4 − 9/2 β)) (eq. DW); works on numbers and CFs."""
    return 2.25 * beta**2 * (a_hat / 9 * (TWO_THIRDS - beta) ** 2 - 1.5 * varpi * beta * (4 - 4.5 * beta))
