"""Closed isoparametric P2 surfaces moved by a displacement field (ALE): sphere, ellipsoid, file."""
from __future__ import annotations

import math

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import ngsolve as ngs

from ..discretization import quadrature
from ..discretization.spaces import vector_p2
from .harmonics import real_harmonic_cf

__all__ = ["Surface", "Perturbation", "sphere", "ellipsoid", "from_file", "unit_sphere_mesh", "reduced_volume",
           "volume_of_reduced", "spheroid_area", "spheroid_axes", "min_radial_extent"]


def reduced_volume(area: float, volume: float) -> float:
    """v = V / ((4π/3) R_A³), R_A = √(A/4π): 1 for a sphere, < 1 otherwise (isoperimetric inequality)."""
    return volume / (4 * math.pi / 3 * (area / (4 * math.pi)) ** 1.5)


def volume_of_reduced(area: float, v: float) -> float:
    """The volume of reduced volume v at area A (inverse of :func:`reduced_volume`)."""
    return v * 4 * math.pi / 3 * (area / (4 * math.pi)) ** 1.5


def spheroid_area(a: float, c: float) -> float:
    """Area of the spheroid with semi-axes (a, a, c) (closed forms; prolate c > a, oblate c < a)."""
    if abs(c - a) < 1e-12 * a:
        return 4 * math.pi * a * a
    if c > a:
        e = math.sqrt(1 - (a / c) ** 2)
        return 2 * math.pi * a * a * (1 + c / (a * e) * math.asin(e))
    e = math.sqrt(1 - (c / a) ** 2)
    return 2 * math.pi * a * a * (1 + (1 - e * e) / e * math.atanh(e))


def spheroid_axes(v: float, kind: str, radius: float = 1.0) -> tuple[float, float, float]:
    """Semi-axes (a, a, c) of the prolate (c > a) or oblate (c < a) spheroid of reduced volume v, 0 < v < 1, with
    the area of the sphere of ``radius`` (R_A = radius)."""
    from scipy.optimize import brentq

    if not 0 < v < 1:
        raise ValueError(f"reduced volume must be in (0, 1) (got {v:g})")

    def v_of(ratio):   # ratio = c/a
        return reduced_volume(spheroid_area(1.0, ratio), 4 * math.pi / 3 * ratio)

    lo, hi = (1.0, 1e4) if kind == "prolate" else (1e-6, 1.0)
    ratio = brentq(lambda r: v_of(r) - v, lo, hi, xtol=1e-15, rtol=1e-15)
    a = radius * math.sqrt(4 * math.pi / spheroid_area(1.0, ratio))
    return a, a, a * ratio


@dataclass(frozen=True)
class Perturbation:
    """Radial perturbation ``amplitude * Y_lm(x̂)`` (real orthonormal harmonic).

    One term A_lm Y_lm of r = R + Σ A_lm Y_lm(x̂), for :func:`sphere` and :func:`ellipsoid` (``[surface]
    perturbation`` in a config).

    Parameters
    ----------
    l : int
        Degree l ≥ 0.
    m : int
        Order m, ``abs(m)`` ≤ l (m < 0: the sine harmonics).
    amplitude : float
        Coefficient A_lm.

    Notes
    -----
    Not checked here: :func:`sphere` and :func:`ellipsoid` raise ValueError for l < 0 or ``abs(m)`` > l.
    Real orthonormal harmonics: paper Sec. "Numerical realization", docs/numerics.md I7.

    Examples
    --------
    >>> surface = sphere(1.0, 0.3, [Perturbation(5, 3, 0.5)])
    """

    l: int
    m: int
    amplitude: float


@dataclass
class Surface:
    """A closed surface Γ_h: the reference mesh plus a total P2 displacement (``mesh.SetDeformation``).

    Made by :func:`sphere`, :func:`ellipsoid` or :func:`from_file` (which set the displacement and the
    orientation); the stepper moves it with :meth:`move`. Its geometry (``normal``, ``projection``,
    ``shape_operator``, ``position``) consists of elementwise CoefficientFunctions on the current surface.

    Parameters
    ----------
    mesh : ngsolve.Mesh
        Pure surface mesh (only boundary elements).
    displacement : ngsolve.GridFunction
        Total displacement X − X_ref in ``VectorH1(order=2)``; it is the mesh's active deformation,
        so every integral, ``x, y, z`` and ``specialcf`` are on the current surface.
    orientation : float, default 1.0
        +1 or −1, so that ``orientation * specialcf.normal(3)`` is the outward normal ν.
    name : str, default "surface"
        What made it (``"sphere"``, ``"ellipsoid"``, ``"file"``).
    meta : dict, optional
        Its construction parameters (e.g. ``radius`` and ``maxh``); default {}.

    Notes
    -----
    A dataclass: the parameters are its attributes.
    """

    mesh: ngs.Mesh
    displacement: ngs.GridFunction
    orientation: float = 1.0
    name: str = "surface"
    meta: dict = field(default_factory=dict)

    # --- geometry of the current surface (elementwise CoefficientFunctions) ---
    @property
    def normal(self) -> ngs.CoefficientFunction:
        """Outward unit normal ν_h."""
        return self.orientation * ngs.specialcf.normal(3)

    @property
    def projection(self) -> ngs.CoefficientFunction:
        """Tangential projection P = I − ν⊗ν."""
        nu = self.normal
        return ngs.Id(3) - ngs.OuterProduct(nu, nu)

    @property
    def shape_operator(self) -> ngs.CoefficientFunction:
        """II = −∇_C ν (docs/numerics.md §0; NGSolve's Weingarten(3) is +∇ν for its normal)."""
        return -self.orientation * ngs.specialcf.Weingarten(3)

    @property
    def position(self) -> ngs.CoefficientFunction:
        """X on the current surface (``x, y, z`` are deformed coordinates once a deformation is set)."""
        return ngs.CF((ngs.x, ngs.y, ngs.z))

    def ds(self, order: int) -> ngs.comp.DifferentialSymbol:
        """Surface measure with an explicit quadrature order (docs/numerics.md §14)."""
        return ngs.ds(intrules={ngs.ET.TRIG: ngs.IntegrationRule(ngs.ET.TRIG, order)})

    def integrate(self, cf, order: int = quadrature.DIAGNOSTIC):
        """∫_Γ cf dS with a fixed quadrature order."""
        return ngs.Integrate(cf, self.mesh, ngs.BND, order=order)

    def area(self, order: int = quadrature.DIAGNOSTIC) -> float:
        return float(self.integrate(ngs.CF(1.0), order))

    def volume(self, order: int = quadrature.DIAGNOSTIC) -> float:
        """Enclosed volume ⅓∫ X·ν dS."""
        return float(self.integrate(ngs.InnerProduct(self.position, self.normal), order)) / 3.0

    def move(self, d: ngs.BaseVector) -> None:
        """X ← X + d (nodewise, on the DOF vector; docs/numerics.md §7). Never ``Set`` into the active field."""
        self.mesh.UnsetDeformation()
        self.displacement.vec.data += d
        self.mesh.SetDeformation(self.displacement)

    def vertex_positions(self):
        """Deformed positions of the element corners, shape (n_elements, 3, 3)."""
        import numpy as np

        ir = ngs.IntegrationRule([(0, 0), (1, 0), (0, 1)], [0, 0, 0])
        pts = self.mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND)
        return np.asarray(self.position(pts)).reshape(-1, 3, 3)


def unit_sphere_mesh(maxh: float) -> ngs.Mesh:
    """Netgen surface mesh of the unit sphere, curved to P2 (``mesh.Curve(2)``)."""
    from netgen.meshing import MeshingStep
    from netgen.occ import OCCGeometry, Pnt, Sphere

    geo = OCCGeometry(Sphere(Pnt(0, 0, 0), 1.0))
    mesh = ngs.Mesh(geo.GenerateMesh(maxh=maxh, perfstepsend=MeshingStep.MESHSURFACE))
    mesh.Curve(2)
    return mesh


def _attach(mesh: ngs.Mesh, target: ngs.CoefficientFunction | None, name: str, meta: dict) -> Surface:
    """Create the displacement field; interpolate ``target − x_ref`` (reference coordinates: no deformation)."""
    mesh.UnsetDeformation()
    fes = vector_p2(mesh)
    disp = ngs.GridFunction(fes, "displacement")
    if target is not None:
        disp.Set(target - ngs.CF((ngs.x, ngs.y, ngs.z)), definedon=mesh.Boundaries(".*"))
    mesh.SetDeformation(disp)
    surf = Surface(mesh, disp, 1.0, name, meta)
    if surf.volume(order=quadrature.ORIENTATION) < 0:  # orientation check ∫X·ν > 0 (docs/numerics.md §5)
        surf.orientation = -1.0
    return surf


def _radial_map(axes: Sequence[float], perturbation: Sequence[Perturbation]):
    xref = ngs.CF((ngs.x, ngs.y, ngs.z))
    xhat = xref / ngs.Norm(xref)
    target = ngs.CF(tuple(float(a) * xhat[i] for i, a in enumerate(axes)))
    for p in perturbation:
        target = target + p.amplitude * real_harmonic_cf(p.l, p.m, xhat) * xhat
    return target


def min_radial_extent(axes: Sequence[float], perturbation: Sequence, n: int = 20000) -> float:
    """min over directions x̂ of the radial extent x̂·X(x̂) of the map of :func:`_radial_map`,
    Σ a_i x̂_i² + Σ A_lm Y_lm(x̂), on n directions (a Fibonacci lattice); ≤ 0 means the surface folds.
    ``perturbation``: terms with l, m, amplitude."""
    import numpy as np

    from .harmonics import fibonacci_directions, harmonic_sum_numpy

    xhat = fibonacci_directions(n)
    return float(((xhat**2) @ np.asarray(axes, dtype=float) + harmonic_sum_numpy(perturbation, xhat)).min())


def sphere(radius: float = 1.0, maxh: float = 0.15, perturbation: Sequence[Perturbation] = ()) -> Surface:
    """Sphere r = R + Σ A_lm Y_lm(x̂) (real orthonormal Y_lm; paper Sec. "Numerical realization", I7).

    A netgen mesh of the unit sphere, curved to P2, mapped to x̂ ↦ (R + Σ A_lm Y_lm(x̂)) x̂: the map minus the
    reference position is set (NGSolve ``Set``) into the P2 displacement.

    Parameters
    ----------
    radius : float, default 1.0
        R.
    maxh : float, default 0.15
        The target mesh size on the sphere of radius R.
    perturbation : sequence of Perturbation, default ()
        The terms A_lm Y_lm(x̂) (objects with ``l``, ``m``, ``amplitude``).

    Returns
    -------
    Surface
        Named ``"sphere"``, with ``meta = {"radius": radius, "maxh": maxh}``, oriented so that ∫ X·ν dS > 0.

    Raises
    ------
    ValueError
        If a term has l < 0 or ``abs(m)`` > l.

    Notes
    -----
    The perturbed radius is not checked here (the config layer refuses amplitudes that fold the surface).
    The typo resolution of the paper's harmonics: docs/numerics.md §11, I7.

    Examples
    --------
    >>> surface = sphere(1.0, 0.3, [Perturbation(5, 3, 0.5)])
    >>> surface.name, surface.orientation
    ('sphere', 1.0)
    """
    mesh = unit_sphere_mesh(maxh / radius)
    target = _radial_map((radius,) * 3, perturbation)
    return _attach(mesh, target, "sphere", {"radius": radius, "maxh": maxh})


def ellipsoid(axes: Sequence[float], maxh: float = 0.15, perturbation: Sequence[Perturbation] = ()) -> Surface:
    """Ellipsoid with semi-axes (a, b, c): x̂ ↦ (a x̂₁, b x̂₂, c x̂₃) + Σ A Y(x̂) x̂ of a unit-sphere mesh.

    Parameters
    ----------
    axes : sequence of float
        The semi-axes (a, b, c) along x, y, z.
    maxh : float, default 0.15
        The target mesh size at the scale of the largest semi-axis (the unit-sphere mesh has ``maxh / max(axes)``).
    perturbation : sequence of Perturbation, default ()
        The terms A_lm Y_lm(x̂), added along x̂.

    Returns
    -------
    Surface
        Named ``"ellipsoid"``, with ``meta = {"axes": list(axes), "maxh": maxh}``, oriented so that
        ∫ X·ν dS > 0.

    Raises
    ------
    ValueError
        If a term has l < 0 or ``abs(m)`` > l.

    Examples
    --------
    >>> surface = ellipsoid((1.2, 1.0, 0.8), maxh=0.2)
    """
    mesh = unit_sphere_mesh(maxh / max(axes))
    return _attach(mesh, _radial_map(axes, perturbation), "ellipsoid", {"axes": list(axes), "maxh": maxh})


def from_file(path: str | Path) -> Surface:
    """Closed triangulated surface read with meshio (checked closed, manifold, orientable); flat P1 geometry.

    The triangles are oriented with outward normals; the surface starts with zero displacement (flat
    triangles, not curved to P2).

    Parameters
    ----------
    path : str or os.PathLike
        A mesh file in a format meshio reads (STL, OBJ, PLY, OFF, VTK/VTU, Gmsh ``.msh``, …).

    Returns
    -------
    Surface
        Named ``"file"``, with ``meta = {"path": str(path)}``, oriented so that ∫ X·ν dS > 0.

    Raises
    ------
    lipidflow.geometry.triangulation.SurfaceFileError
        If the file is missing, unreadable or not a single closed, orientable, manifold triangulated surface
        (a one-line message starting with the file name).
    """
    from .meshfile import mesh_from_file

    mesh = mesh_from_file(path)
    return _attach(mesh, None, "file", {"path": str(path)})
