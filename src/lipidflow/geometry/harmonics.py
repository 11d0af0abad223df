"""Real orthonormal spherical harmonics as polynomials in the unit position (for NGSolve and numpy)."""
from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import legendre as npleg

__all__ = ["real_harmonic_norm", "real_harmonic_terms", "real_harmonic_numpy", "real_harmonic_cf",
           "fibonacci_directions", "harmonic_sum_numpy"]


def real_harmonic_norm(l: int, m: int) -> float:
    r"""Prefactor :math:`c_{lm}` of the real orthonormal harmonic (:math:`\int_{S^2} Y^2 = 1`).

    Notes
    -----
    For :math:`m \neq 0`, :math:`Y_{lm} = \sqrt2 N_{l|m|} P_l^{|m|}(\cos\theta)\,\{\cos,\sin\}(|m|\phi)` with
    :math:`N_{lm} = \sqrt{(2l+1)(l-m)!/(4\pi(l+m)!)}` (paper, Sec. "Numerical realization", with the typo
    resolution docs/numerics.md I7); for :math:`m=0` the factor :math:`\sqrt2` is absent.
    Using :math:`\sin^{|m|}\theta\,e^{i|m|\phi} = (x+iy)^{|m|}` and
    :math:`P_l^{m}(z) = (1-z^2)^{m/2} P_l^{(m)}(z)` (no Condon–Shortley sign: it only rotates the shape),
    :math:`Y_{lm} = c_{lm}\,\{\mathrm{Re},\mathrm{Im}\}(x+iy)^{|m|}\, P_l^{(|m|)}(z)`.
    """
    _check_lm(l, m)
    am = abs(m)
    n = math.sqrt((2 * l + 1) / (4 * math.pi) * math.factorial(l - am) / math.factorial(l + am))
    return n * (math.sqrt(2.0) if m != 0 else 1.0)


def _check_lm(l: int, m: int) -> None:
    if l < 0 or abs(m) > l:
        raise ValueError(f"spherical harmonic needs l >= 0 and |m| <= l, got l={l}, m={m}")


def real_harmonic_terms(l: int, m: int):
    """Return (c, xy_terms, z_coeffs): Y = c * sum_k a_k x^{p_k} y^{q_k} * sum_j z_coeffs[j] z^j."""
    _check_lm(l, m)
    am = abs(m)
    # m-th derivative of the Legendre polynomial P_l, as power-series coefficients in z
    zc = npleg.leg2poly(npleg.legder([0] * l + [1], am) if am else [0] * l + [1])
    xy = []
    for k in range(am + 1):  # (x + i y)^am = sum_k binom * x^(am-k) (i y)^k
        coef = math.comb(am, k)
        ik = [1, 1j, -1, -1j][k % 4]
        part = (coef * ik).real if m >= 0 else (coef * ik).imag
        if part != 0:
            xy.append((part, am - k, k))
    return real_harmonic_norm(l, m), xy, np.asarray(zc, dtype=float)


def real_harmonic_numpy(l: int, m: int, xhat: np.ndarray) -> np.ndarray:
    """Evaluate the real orthonormal harmonic at unit vectors ``xhat`` (shape (..., 3))."""
    c, xy, zc = real_harmonic_terms(l, m)
    x, y, z = xhat[..., 0], xhat[..., 1], xhat[..., 2]
    return c * sum(a * x**p * y**q for a, p, q in xy) * np.polynomial.polynomial.polyval(z, zc)


def real_harmonic_cf(l: int, m: int, xhat):
    """The same harmonic as an NGSolve CoefficientFunction of a unit-vector CoefficientFunction ``xhat``."""
    c, xy, zc = real_harmonic_terms(l, m)
    x, y, z = xhat[0], xhat[1], xhat[2]
    pxy = sum(a * x**p * y**q for a, p, q in xy)
    pz = 0
    for j in reversed(range(len(zc))):  # Horner
        pz = pz * z + float(zc[j])
    return c * pxy * pz


def fibonacci_directions(n: int = 20000) -> np.ndarray:
    """n nearly uniformly spread unit vectors (a Fibonacci lattice on the sphere), shape (n, 3): where the
    extremes of a harmonic expansion are sampled."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    rho = np.sqrt(1 - z * z)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def harmonic_sum_numpy(terms, xhat: np.ndarray) -> np.ndarray:
    """Σ A_lm Y_lm(x̂) at the unit vectors ``xhat`` (shape (..., 3)) of terms with ``l``, ``m``, ``amplitude``."""
    out = np.zeros(xhat.shape[:-1])
    for t in terms:
        out = out + t.amplitude * real_harmonic_numpy(t.l, t.m, xhat)
    return out

