"""Non-uniform initial order parameter β⁰ (``[initial] beta`` as a table) and its CoefficientFunction.

``[initial] beta`` is a float (uniform β⁰) or a table (:class:`BetaField`)::

    β⁰(X) = mean + Σ_k A_k Y_{l_k m_k}(x̂),      x̂ = (X − c)/‖X − c‖,  c = ∫X dS / area(Γ_0)   (background)
    β⁰ ← β⁰ + (value − β⁰)·½(1 − tanh((θ − θ_r)/w))   for each patch in turn,  θ = ∠(x̂, direction)
    β⁰ ← β⁰ + η,   η = P1 interpolant of i.i.d. U[−noise, noise] vertex values (numpy default_rng(seed))

Y_lm are the real orthonormal harmonics of :mod:`.harmonics` (the convention of ``[surface] perturbation``).
This module must not import :mod:`lipidflow.config` (config imports it): the shared schema pieces are in
:mod:`lipidflow._schema`.
"""
from __future__ import annotations

import math
from typing import Annotated, Any, Sequence

import ngsolve as ngs
from pydantic import AfterValidator, Field, TypeAdapter, ValidationError, WrapValidator

from .._schema import HarmonicTerm, _Strict
from .harmonics import real_harmonic_cf

__all__ = ["BetaHarmonic", "BetaPatch", "BetaField", "BetaInitial", "beta_initial_cf", "surface_centroid"]

_TWO_THIRDS = 2.0 / 3.0


def _open(lo: float, hi: float):
    def check(v):
        if not lo < v < hi:
            raise ValueError(f"must be in ({lo:g}, {hi:g})")
        return v
    check.bounds = f"({lo:g}, {hi:g})"  # read by the config reference (docs/_ext)
    return AfterValidator(check)


def _at_least(lo):
    def check(v):
        if v < lo:
            raise ValueError(f"must be >= {lo:g}")
        return v
    check.bounds = f"≥ {lo:g}"  # read by the config reference (docs/_ext)
    return AfterValidator(check)


#: one term A·Y_lm(x̂) of β⁰: the same table as a ``[surface] perturbation`` term
BetaHarmonic = HarmonicTerm


def _nonzero(v: list[float]) -> list[float]:
    if len(v) != 3 or math.hypot(*v) == 0.0:
        raise ValueError("must be a non-zero vector [x, y, z]")
    return v


class BetaPatch(_Strict):
    """β⁰ = value on the spherical cap θ < radius_deg about ``direction`` (seen from the centroid), blended into
    the background with ½(1 − tanh((θ − θ_r)/w)), w = width_deg (angles in degrees; ``direction`` need not be a
    unit vector: it is normalised when used)."""

    direction: Annotated[list[float], AfterValidator(_nonzero)]
    """Axis of the cap, a non-zero [x, y, z] seen from the centroid."""
    radius_deg: Annotated[float, _open(0, 180)]
    """Angular radius θ_r of the cap, in degrees."""
    value: float
    """β⁰ inside the cap."""
    width_deg: Annotated[float, _open(0, 180)]
    """Width w of the tanh rim, in degrees."""


class BetaField(_Strict):
    """``[initial.beta]`` table: mean + Σ amplitude·Y_lm(x̂), then the patches (``patch`` first, then ``patches``
    in order; inside a later cap, away from its rim, its value replaces the earlier ones), then the nodal noise."""

    mean: float = _TWO_THIRDS
    """Background value of β⁰."""
    perturbation: list[BetaHarmonic] = []
    """Harmonic terms {l, m, amplitude} added to the mean (real orthonormal Y_lm about the centroid)."""
    patch: BetaPatch | None = None
    """One cap ``{direction, radius_deg, value, width_deg}``."""
    patches: list[BetaPatch] = []
    """Further caps, applied in order after ``patch``."""
    noise: Annotated[float, _at_least(0)] = 0.0
    """Amplitude of the uniform nodal noise U[−noise, noise] at the vertices."""
    seed: Annotated[int, _at_least(0)] = 0
    """Seed of the noise (numpy default_rng)."""

    def all_patches(self) -> list[BetaPatch]:
        """``patch`` (if given) followed by ``patches``."""
        return ([self.patch] if self.patch is not None else []) + list(self.patches)


_FLOAT = TypeAdapter(Annotated[float, Field(strict=True, allow_inf_nan=False)])


def _dispatch(value: Any, handler):
    """A table is a BetaField, anything else a float: one branch's errors only, located under the key
    (``initial.beta.patch.radius_deg``), not pydantic's per-union-member ``beta.float`` / ``beta.BetaField``."""
    if isinstance(value, (dict, BetaField)):
        return BetaField.model_validate(value)
    try:
        return _FLOAT.validate_python(value)
    except ValidationError as err:
        if err.errors()[0]["type"] == "finite_number":
            raise
        raise ValueError("must be a number (uniform β⁰) or a table with keys mean, perturbation, patch, patches, "
                         "noise, seed") from None


#: type of ``[initial] beta``: a float (uniform β⁰; a TOML integer is accepted as a float, a bool is not) or a
#: :class:`BetaField` table. Use as ``beta: BetaInitial = 2.0 / 3.0``.
BetaInitial = Annotated[float | BetaField, WrapValidator(_dispatch)]


def surface_centroid(surface) -> tuple[float, float, float]:
    """c = ∫_Γ X dS / area(Γ) on the current surface."""
    total = surface.integrate(surface.position)
    area = surface.area()
    return tuple(float(total[i]) / area for i in range(3))


def _logistic_step(theta, theta_r: float, w: float):
    """½(1 − tanh((θ − θ_r)/w)) = 1/(1 + exp(2(θ − θ_r)/w)), the exponent clipped to ±60 (NGSolve has no tanh)."""
    u = 2.0 * (theta - theta_r) / w
    u = ngs.IfPos(u - 60.0, 60.0, ngs.IfPos(-60.0 - u, -60.0, u))
    return 1.0 / (1.0 + ngs.exp(u))


def _noise_cf(mesh, noise: float, seed: int):
    """η: P1 GridFunction (H1 order 1 on the boundary elements) with vertex values U[−noise, noise) from
    ``numpy.random.default_rng(seed)``. The vertex DOFs of P1 are nodal values, so η is their piecewise linear
    interpolant and ‖η‖ ≤ noise everywhere (P2 DOFs are hierarchical, not nodal: hence not drawn in P2).
    P1 ⊂ P2 on the same (curved) elements, so setting β⁰ into P2 reproduces η exactly."""
    import numpy as np

    fes = ngs.H1(mesh, order=1, definedon=mesh.Boundaries(".*"))
    gf = ngs.GridFunction(fes, "beta_noise")
    gf.vec.FV().NumPy()[:] = np.random.default_rng(seed).uniform(-noise, noise, fes.ndof)
    return gf


def beta_initial_cf(spec: float | BetaField, surface, centroid: Sequence[float] | None = None):
    """β⁰ of ``spec`` on ``surface`` (the formulas of the module docstring): a float for a float spec, else a
    CoefficientFunction.

    x̂ uses X = ``surface.position``, the coordinates of the surface at the time the CF is evaluated (``Set``):
    set it on Γ_0 (tangential redistribution of the nodes does not change it). ``centroid`` defaults to
    :func:`surface_centroid` now; x̂ is only meaningful for surfaces star-shaped about c.
    """
    if not isinstance(spec, BetaField):
        return float(spec)
    beta = ngs.CF(float(spec.mean))
    patches = spec.all_patches()
    if spec.perturbation or patches:
        c = surface_centroid(surface) if centroid is None else tuple(float(v) for v in centroid)
        r = surface.position - ngs.CF(c)
        xhat = r / ngs.Norm(r)
        for h in spec.perturbation:
            beta = beta + float(h.amplitude) * real_harmonic_cf(h.l, h.m, xhat)
        for p in patches:
            n = math.hypot(*p.direction)
            d = ngs.CF(tuple(float(v) / n for v in p.direction))
            theta = ngs.atan2(ngs.Norm(ngs.Cross(xhat, d)), ngs.InnerProduct(xhat, d))
            s = _logistic_step(theta, math.radians(p.radius_deg), math.radians(p.width_deg))
            beta = beta + (float(p.value) - beta) * s
    if spec.noise > 0:
        beta = beta + _noise_cf(surface.mesh, float(spec.noise), int(spec.seed))
    return beta
