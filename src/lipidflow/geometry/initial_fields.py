"""Non-uniform initial values of a model's scalar field φ (``[initial] <field>`` as a table; for BE and LH the
field is β: ``[initial.beta]``) and their CoefficientFunction.

``[initial] <field>`` is a float (uniform φ⁰) or a table (:class:`InitialTable`)::

    φ⁰(X) = mean + Σ_k A_k Y_{l_k m_k}(x̂),      x̂ = (X − c)/‖X − c‖,  c = ∫X dS / area(Γ_0)   (background)
    φ⁰ ← φ⁰ + (value − φ⁰)·½(1 − tanh((θ − θ_r)/w))   for each patch in turn,  θ = ∠(x̂, direction)
    φ⁰ ← φ⁰ + η,   η = P1 interpolant of i.i.d. U[−noise, noise] vertex values (numpy default_rng(seed))

Y_lm are the real orthonormal harmonics of :mod:`.harmonics` (the convention of ``[surface] perturbation``); an
unset ``mean`` is the field's declared initial value. This module must not import :mod:`lipidflow.config`
(config imports it): the shared schema pieces are in :mod:`lipidflow._schema`.
"""
from __future__ import annotations

import math
from typing import Annotated, Any, Sequence

import ngsolve as ngs
from pydantic import AfterValidator, Field, TypeAdapter, ValidationError, WrapValidator

from .._schema import HarmonicTerm, _Strict
from .harmonics import fibonacci_directions, harmonic_sum_numpy, real_harmonic_cf

__all__ = ["InitialPatch", "InitialTable", "InitialValue", "initial_field_cf", "initial_value_range",
           "surface_centroid"]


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


def _nonzero(v: list[float]) -> list[float]:
    if len(v) != 3 or math.hypot(*v) == 0.0:
        raise ValueError("must be a non-zero vector [x, y, z]")
    return v


class InitialPatch(_Strict):
    """φ⁰ = value on the spherical cap θ < radius_deg about ``direction`` (seen from the centroid), blended into
    the background with ½(1 − tanh((θ − θ_r)/w)), w = width_deg (angles in degrees; ``direction`` need not be a
    unit vector: it is normalised when used)."""

    direction: Annotated[list[float], AfterValidator(_nonzero)]
    """Axis of the cap, a non-zero [x, y, z] seen from the centroid."""
    radius_deg: Annotated[float, _open(0, 180)]
    """Angular radius θ_r of the cap, in degrees."""
    value: float
    """φ⁰ inside the cap."""
    width_deg: Annotated[float, _open(0, 180)]
    """Width w of the tanh rim, in degrees."""


class InitialTable(_Strict):
    """``[initial.<field>]`` table: mean + Σ amplitude·Y_lm(x̂), then the patches (``patch`` first, then
    ``patches`` in order; inside a later cap, away from its rim, its value replaces the earlier ones), then the
    nodal noise."""

    mean: float | None = None
    """Background value of φ⁰ (unset: the field's declared initial value, 2/3 for β)."""
    perturbation: list[HarmonicTerm] = []
    """Harmonic terms {l, m, amplitude} added to the mean (real orthonormal Y_lm about the centroid)."""
    patch: InitialPatch | None = None
    """One cap ``{direction, radius_deg, value, width_deg}``."""
    patches: list[InitialPatch] = []
    """Further caps, applied in order after ``patch``."""
    noise: Annotated[float, _at_least(0)] = 0.0
    """Amplitude of the uniform nodal noise U[−noise, noise] at the vertices."""
    seed: Annotated[int, _at_least(0)] = 0
    """Seed of the noise (numpy default_rng)."""

    def all_patches(self) -> list[InitialPatch]:
        """``patch`` (if given) followed by ``patches``."""
        return ([self.patch] if self.patch is not None else []) + list(self.patches)


_FLOAT = TypeAdapter(Annotated[float, Field(strict=True, allow_inf_nan=False)])


def _dispatch(value: Any, handler):
    """A table is an InitialTable, anything else a float: one branch's errors only, located under the key
    (``initial.<field>.patch.radius_deg``), not pydantic's per-union-member ``<field>.float`` /
    ``<field>.InitialTable``."""
    if isinstance(value, (dict, InitialTable)):
        return InitialTable.model_validate(value)
    try:
        return _FLOAT.validate_python(value)
    except ValidationError as err:
        if err.errors()[0]["type"] == "finite_number":
            raise
        raise ValueError("must be a number (uniform) or a table with keys mean, perturbation, patch, patches, "
                         "noise, seed") from None


#: type of ``[initial] <field>``: a float (uniform φ⁰; a TOML integer is accepted as a float, a bool is not) or an
#: :class:`InitialTable`. Use as ``phi: InitialValue | None = None``.
InitialValue = Annotated[float | InitialTable, WrapValidator(_dispatch)]


def initial_value_range(spec: float | InitialTable, mean: float) -> tuple[float, float]:
    """[lo, hi] enclosing the values of φ⁰ = ``spec`` (``mean``: the table's mean if it has none).

    The harmonic background's extremes are sampled on 20000 directions (:func:`.harmonics.fibonacci_directions`);
    a patch blends convexly, so it widens the range at most to its value; the noise adds ±noise. For a table the
    enclosure can be wider than the values taken (a patch need not meet the background's extremes)."""
    if not isinstance(spec, InitialTable):
        return float(spec), float(spec)
    m = mean if spec.mean is None else spec.mean
    bg = harmonic_sum_numpy(spec.perturbation, fibonacci_directions()) if spec.perturbation else [0.0]
    lo, hi = m + float(min(bg)), m + float(max(bg))
    for p in spec.all_patches():
        lo, hi = min(lo, p.value), max(hi, p.value)
    return lo - spec.noise, hi + spec.noise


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
    P1 ⊂ P2 on the same (curved) elements, so setting φ⁰ into P2 reproduces η exactly."""
    import numpy as np

    fes = ngs.H1(mesh, order=1, definedon=mesh.Boundaries(".*"))
    gf = ngs.GridFunction(fes, "noise")
    gf.vec.FV().NumPy()[:] = np.random.default_rng(seed).uniform(-noise, noise, fes.ndof)
    return gf


def initial_field_cf(spec: float | InitialTable, surface, mean: float | None = None,
                     centroid: Sequence[float] | None = None):
    """φ⁰ of ``spec`` on ``surface`` (the formulas of the module docstring): a float for a float spec, else a
    CoefficientFunction; ``mean`` is used when the table has none (the field's declared initial value).

    x̂ uses X = ``surface.position``, the coordinates of the surface at the time the CF is evaluated (``Set``):
    set it on Γ_0 (tangential redistribution of the nodes does not change it). ``centroid`` defaults to
    :func:`surface_centroid` now; x̂ is only meaningful for surfaces star-shaped about c.
    """
    if not isinstance(spec, InitialTable):
        return float(spec)
    phi = ngs.CF(float(spec.mean if spec.mean is not None else mean))
    patches = spec.all_patches()
    if spec.perturbation or patches:
        c = surface_centroid(surface) if centroid is None else tuple(float(v) for v in centroid)
        r = surface.position - ngs.CF(c)
        xhat = r / ngs.Norm(r)
        for h in spec.perturbation:
            phi = phi + float(h.amplitude) * real_harmonic_cf(h.l, h.m, xhat)
        for p in patches:
            n = math.hypot(*p.direction)
            d = ngs.CF(tuple(float(v) / n for v in p.direction))
            theta = ngs.atan2(ngs.Norm(ngs.Cross(xhat, d)), ngs.InnerProduct(xhat, d))
            s = _logistic_step(theta, math.radians(p.radius_deg), math.radians(p.width_deg))
            phi = phi + (float(p.value) - phi) * s
    if spec.noise > 0:
        phi = phi + _noise_cf(surface.mesh, float(spec.noise), int(spec.seed))
    return phi
