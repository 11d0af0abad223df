"""A new triangulation of the current curved P2 surface (issue 22; docs/remeshing.md).

1. **Sample** the isoparametric P2 surface Γ_h: every curved element subdivided k×k into flat triangles whose
   corners lie on Γ_h (:func:`sampled_triangulation`);
2. **mesh** that sample with netgen's STL surface mesher (it ships with NGSolve), the local size restricted to
   h ≈ c/|k|_max within [minh, maxh] (:func:`remesh`; |k|_max the largest principal curvature of the old element);
3. **project** the new vertices onto the *curved* old elements (closest point, Gauss–Newton on each candidate
   element's quadratic map; :class:`P2Patches`), then build the isoparametric P2 surface on them: flat reference
   mesh on the projected vertices, the edge midpoints those of the quadratic edges perpendicular to the old
   surface's smooth normal N at both vertices (:func:`normal_midpoints`; the P2 displacement's edge DOFs by
   :func:`set_p2_nodal`). The edge midpoints are projected too: the fields are evaluated there.

The old surface's quantities are then evaluated at the projected points by (element, reference coordinates)
(:meth:`P2Patches.evaluate`): this module only places the points; the field transfer is
:mod:`lipidflow.timestepping.transfer`.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np
import ngsolve as ngs
from scipy.spatial import cKDTree

__all__ = ["surface_from", "reference_surface", "P2Patches", "sampled_triangulation", "curvature_magnitude", "remesh",
           "set_p2_nodal", "mesh_edges",
           "element_points", "RemeshError", "LAGRANGE_NODES"]

#: reference coordinates of the six Lagrange nodes of a P2 triangle: corners, then edge midpoints
LAGRANGE_NODES = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.5, 0.0), (0.5, 0.5), (0.0, 0.5)]

#: an H1 order-2 edge DOF of NGSolve is the coefficient of a bubble that is −1/8 at the edge midpoint (NGSolve
#: 6.2.2608; tests/unit/test_remesh.py measures it)
_EDGE_BUBBLE_AT_MIDPOINT = -0.125


class RemeshError(RuntimeError):
    """The mesher failed or its triangulation is not a closed surface (the run stops, its checkpoint kept)."""


def _basis(ref: np.ndarray) -> np.ndarray:
    """The six quadratic Lagrange functions at reference points ``ref`` (…, 2) → (…, 6)."""
    xi, eta = ref[..., 0], ref[..., 1]
    l0, l1, l2 = 1.0 - xi - eta, xi, eta
    return np.stack([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2,
                     4 * l2 * l0], axis=-1)


def _basis_grad(ref: np.ndarray) -> np.ndarray:
    """∂/∂(ξ, η) of the six Lagrange functions: (…, 6, 2)."""
    xi, eta = ref[..., 0], ref[..., 1]
    l0 = 1.0 - xi - eta
    dxi = np.stack([1 - 4 * l0, 4 * xi - 1, 0 * xi, 4 * (l0 - xi), 4 * eta, -4 * eta], axis=-1)
    deta = np.stack([1 - 4 * l0, 0 * xi, 4 * eta - 1, -4 * xi, 4 * xi, 4 * (l0 - eta)], axis=-1)
    return np.stack([dxi, deta], axis=-1)


def element_points(mesh: ngs.Mesh, elements: np.ndarray, ref: np.ndarray):
    """NGSolve mesh points on the boundary elements ``elements`` at reference coordinates ``ref`` (n, 2): any
    CoefficientFunction (a GridFunction of any space) evaluates on them, ``cf(points)``."""
    template = mesh.MapToAllElements({ngs.ET.TRIG: ngs.IntegrationRule([(0.0, 0.0)], [0.0])}, ngs.BND)
    pts = np.zeros(len(elements), dtype=template.dtype)
    pts["x"], pts["y"] = ref[:, 0], ref[:, 1]
    pts["meshptr"], pts["VorB"] = template["meshptr"][0], template["VorB"][0]
    pts["nr"], pts["facetnr"] = elements, -1
    return pts


def _lagrange_values(surface, cf, dim: int) -> np.ndarray:
    ir = ngs.IntegrationRule(LAGRANGE_NODES, [0.0] * 6)
    pts = surface.mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND)
    return np.asarray(cf(pts)).reshape(-1, 6, dim)


def _subdivision(k: int):
    """Reference points and triangles of a k×k subdivision of the reference triangle (corners first)."""
    index, ref = {}, []
    for j in range(k + 1):
        for i in range(k + 1 - j):
            index[(i, j)] = len(ref)
            ref.append((i / k, j / k))
    tris = []
    for j in range(k):
        for i in range(k - j):
            tris.append((index[(i, j)], index[(i + 1, j)], index[(i, j + 1)]))
            if i + j < k - 1:
                tris.append((index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]))
    return np.array(ref), np.array(tris)


class P2Patches:
    """The quadratic element maps X_T(ξ) of the current surface (exact: the isoparametric P2 geometry is quadratic
    in the reference coordinates) and closest-point projection onto them.

    ``k``: the subdivision of each element whose points seed the projection (and :func:`sampled_triangulation`).
    """

    def __init__(self, surface, k: int = 3):
        self.surface = surface
        self.nodes = _lagrange_values(surface, surface.position, 3)          # (ne, 6, 3)
        self.ref, self.sub_tris = _subdivision(k)
        self.samples = np.einsum("sj,ejd->esd", _basis(self.ref), self.nodes)   # (ne, ns, 3)
        self._tree = cKDTree(self.samples.reshape(-1, 3))

    @property
    def n_elements(self) -> int:
        return len(self.nodes)

    def position(self, elements: np.ndarray, ref: np.ndarray) -> np.ndarray:
        return np.einsum("nj,njd->nd", _basis(ref), self.nodes[elements])

    def project(self, q: np.ndarray, candidates: int = 10, iterations: int = 8):
        """Closest points of ``q`` (n, 3) on Γ_h: (element, reference coordinates (n, 2), point (n, 3), distance).

        The elements of the ``candidates`` nearest sample points are each searched by Gauss–Newton on
        |X_T(ξ) − q|², ξ kept in the reference triangle; the nearest result wins."""
        q = np.asarray(q, dtype=float)
        _, idx = self._tree.query(q, k=candidates)
        idx = np.atleast_2d(idx.reshape(len(q), -1))
        ns = self.samples.shape[1]
        best_d = np.full(len(q), np.inf)
        best_e = np.zeros(len(q), dtype=np.int64)
        best_ref = np.zeros((len(q), 2))
        best_x = np.zeros((len(q), 3))
        for c in range(idx.shape[1]):
            el = idx[:, c] // ns
            ref = self.ref[idx[:, c] % ns].copy()
            nodes = self.nodes[el]
            for _ in range(iterations):
                x = np.einsum("nj,njd->nd", _basis(ref), nodes)
                J = np.einsum("njk,njd->ndk", _basis_grad(ref), nodes)           # (n, 3, 2)
                r = q - x
                JtJ = np.einsum("ndk,ndl->nkl", J, J)
                step = np.linalg.solve(JtJ, np.einsum("ndk,nd->nk", J, r)[..., None])[..., 0]
                ref = _clip_to_triangle(ref + step)
            x = np.einsum("nj,njd->nd", _basis(ref), nodes)
            d = np.linalg.norm(q - x, axis=1)
            better = d < best_d
            best_d[better], best_e[better], best_ref[better], best_x[better] = d[better], el[better], \
                ref[better], x[better]
        return best_e, best_ref, best_x, best_d

    def smooth_normal(self) -> ngs.GridFunction:
        return self.smooth_normal_of(self.surface)

    @staticmethod
    def smooth_normal_of(surface) -> ngs.GridFunction:
        """N: the P2 interpolant of the outward normal ν (continuous across the element edges, where ν jumps)."""
        from ..discretization.spaces import BND, vector_p2

        mesh = surface.mesh
        N = ngs.GridFunction(vector_p2(mesh))
        N.Set(surface.normal, definedon=mesh.Boundaries(BND))
        return N

    def evaluate(self, cf, elements: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """``cf`` (a GridFunction or CoefficientFunction on the old mesh) at the points (element, ξ): (n, dim)."""
        vals = np.asarray(cf(element_points(self.surface.mesh, elements, ref)))
        return vals.reshape(len(elements), -1)


def _clip_to_triangle(ref: np.ndarray) -> np.ndarray:
    ref = np.clip(ref, 0.0, 1.0)
    s = ref.sum(axis=1)
    over = s > 1.0
    ref[over] /= s[over, None]
    return ref


def sampled_triangulation(patches: P2Patches):
    """The k×k flat subdivision of every curved element, shared points merged: (points (n, 3), triangles (m, 3)),
    oriented outward."""
    from .meshfile import _merge_points
    from .triangulation import orient_triangulation

    ne, ns = patches.samples.shape[:2]
    pts = patches.samples.reshape(-1, 3)
    tris = (patches.sub_tris[None] + ns * np.arange(ne)[:, None, None]).reshape(-1, 3)
    diag = float(np.linalg.norm(pts.max(0) - pts.min(0)))
    pts, tris = _merge_points(pts, tris, 1e-9 * diag)
    return pts, orient_triangulation(pts, tris, name="sampled surface")


def curvature_magnitude(surface, N: ngs.GridFunction | None = None) -> np.ndarray:
    """|k|_max of every element: the largest |principal curvature| over its six nodes, from II_h = −P∇_C N P with N
    the P2 interpolant of ν (continuous: the Weingarten map of the element maps jumps across the edges, and its
    element-scale noise read as curvature after a remesh). ``N``: that interpolant, if it is at hand."""
    from ..discretization.surface_ops import G

    N = P2Patches.smooth_normal_of(surface) if N is None else N
    P = surface.projection
    II = _lagrange_values(surface, -(P * G(N) * P), 9).reshape(-1, 6, 3, 3)
    sym = 0.5 * (II + np.swapaxes(II, -1, -2))
    return np.abs(np.linalg.eigvalsh(sym)).max(axis=(-1, -2))


@dataclass
class RemeshResult:
    """The new flat reference triangulation (vertices on the old P2 surface), its edges' projected midpoints and
    the closest points (element, reference coordinates) on the old surface of its vertices and of its midpoints;
    ``edges`` the vertex pairs of the mesh's edges in its numbering."""

    points: np.ndarray
    triangles: np.ndarray
    vertex_source: tuple[np.ndarray, np.ndarray]
    mesh: ngs.Mesh
    edges: np.ndarray
    midpoints: np.ndarray
    midpoint_source: tuple[np.ndarray, np.ndarray]
    max_projection_distance: float


def remesh(patches: P2Patches, maxh: float, minh: float, curvature_factor: float, sample: int = 3,
           grading: float = 0.3) -> RemeshResult:
    """A new triangulation of the surface of ``patches`` (module docstring): local size
    h = clip(``curvature_factor``/|k|_max, ``minh``, ``maxh``) at each old element's corners, netgen's STL mesher,
    vertices and edge midpoints projected onto the curved old elements."""
    from netgen.meshing import MeshingParameters, MeshingStep
    from netgen.stl import STLGeometry

    import meshio

    from .meshfile import ngsolve_surface_mesh
    from .triangulation import SurfaceFileError, orient_triangulation

    pts, tris = sampled_triangulation(patches)
    N = patches.smooth_normal()
    kmax = curvature_magnitude(patches.surface, N)
    h = np.clip(curvature_factor / np.maximum(kmax, 1e-12), minh, maxh)
    # the local sizes at the sample points, as a netgen mesh-size file (mp.RestrictH was not followed by the STL
    # mesher: edges of 0.25 where 0.12 was asked, against 0.15 from the file)
    ns = patches.samples.shape[1]
    corners = patches.samples.reshape(-1, 3)
    with tempfile.TemporaryDirectory(prefix="lipidflow-remesh-") as tmp:
        path, sizes = os.path.join(tmp, "surface.stl"), os.path.join(tmp, "sizes.txt")
        meshio.write(path, meshio.Mesh(pts, [("triangle", tris)]), binary=True)
        np.savetxt(sizes, np.column_stack([corners, np.repeat(h, ns)]), header=str(len(corners)), footer="0",
                   comments="")
        mp = MeshingParameters(maxh=maxh, grading=grading, meshsizefilename=sizes,
                               perfstepsend=MeshingStep.MESHSURFACE)
        try:
            ngmesh = STLGeometry(path).GenerateMesh(mp=mp)
        except Exception as exc:  # noqa: BLE001 - netgen raises plain exceptions
            raise RemeshError(f"netgen's surface mesher failed: {exc}") from None
    new_pts = np.array(ngmesh.Coordinates(), dtype=float)
    new_tris = np.array([[v.nr - 1 for v in el.vertices] for el in ngmesh.Elements2D()], dtype=np.int64)
    try:
        new_tris = orient_triangulation(new_pts, new_tris, name="remeshed surface")
    except SurfaceFileError as exc:
        raise RemeshError(str(exc)) from None
    ve, vref, vx, vd = patches.project(new_pts)
    mesh = ngsolve_surface_mesh(vx, new_tris)
    ev = mesh_edges(mesh)
    me, mref, mx, md = patches.project(0.5 * (vx[ev[:, 0]] + vx[ev[:, 1]]))
    mid = normal_midpoints(vx, ev, patches.evaluate(N, ve, vref))
    return RemeshResult(vx, new_tris, (ve, vref), mesh, ev, mid, (me, mref), float(max(vd.max(), 0.0)))


def normal_midpoints(points: np.ndarray, edges: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Midpoints of the quadratic edges through the vertices ``points`` that are perpendicular to the vertex
    normals at both ends (as near as one quadratic can be: the mean of the two conditions), (n_edges, 3).

    For the quadratic c(t) from a to b with control point (a + b)/2 + s n̄, n̄ ∝ n_a + n_b, the conditions
    c'(0)·n_a = 0 and c'(1)·n_b = 0 summed give s = (b − a)·(n_b − n_a) / (2 n̄·(n_a + n_b)); the midpoint is
    (a + b)/2 + s n̄/2 (on a circle of radius R: the sag L²/8R of a chord L, to O(L⁴)). The closest point on the
    old curved surface instead inherits the kinks of the old C⁰ surface inside the new elements: on the paper
    surface U_H of the new mesh's own curvature was 21.33 / 20.45 / 20.25 against 20.68 / 20.20 / 20.10 before
    the remesh (maxh 0.3 / 0.2 / 0.15); with these midpoints 20.77 / 20.06 / 20.12 (docs/remeshing.md)."""
    n = normals / np.linalg.norm(normals, axis=1)[:, None]
    a, b = points[edges[:, 0]], points[edges[:, 1]]
    na, nb = n[edges[:, 0]], n[edges[:, 1]]
    nsum = na + nb
    nbar = nsum / np.linalg.norm(nsum, axis=1)[:, None]
    s = np.einsum("ij,ij->i", b - a, nb - na) / (2 * np.einsum("ij,ij->i", nbar, nsum))
    return 0.5 * (a + b) + 0.5 * s[:, None] * nbar


def mesh_edges(mesh: ngs.Mesh) -> np.ndarray:
    """The two vertex numbers of every edge, in the mesh's edge numbering: (n_edges, 2)."""
    return np.array([[v.nr for v in e.vertices] for e in mesh.edges], dtype=np.int64)


def set_p2_nodal(gf: ngs.GridFunction, vertex_values: np.ndarray, midpoint_values: np.ndarray | None = None,
                 edges: np.ndarray | None = None) -> None:
    """Set an H1/VectorH1 GridFunction of order 2 from its values at the vertices (nv, dim) and at the edge
    midpoints (n_edges, dim) in the mesh's numbering (the P2 nodal interpolant: its DOFs are hierarchical — vertex
    values, then edge-bubble coefficients); of order 1 from the vertex values alone. ``edges``: of
    :func:`mesh_edges`, if at hand."""
    mesh, fes = gf.space.mesh, gf.space
    dim = gf.dim
    nv, ned = mesh.nv, len(mesh.edges)
    nscalar = fes.ndof // dim
    if nscalar not in (nv, nv + ned):
        raise ValueError(f"set_p2_nodal needs an H1 space of order 1 or 2 without other DOFs (ndof {fes.ndof})")
    vv = np.asarray(vertex_values, dtype=float).reshape(nv, dim)
    vec = gf.vec.FV().NumPy()
    for c in range(dim):
        vec[c * nscalar: c * nscalar + nv] = vv[:, c]
    if nscalar == nv:
        return
    ev = mesh_edges(mesh) if edges is None else edges
    mv = np.asarray(midpoint_values, dtype=float).reshape(ned, dim)
    bubble = (mv - 0.5 * (vv[ev[:, 0]] + vv[ev[:, 1]])) / _EDGE_BUBBLE_AT_MIDPOINT
    for c in range(dim):
        vec[c * nscalar + nv: (c + 1) * nscalar] = bubble[:, c]


def surface_from(result: RemeshResult, meta: dict | None = None):
    """The isoparametric P2 surface of a :class:`RemeshResult`: its flat mesh plus the P2 displacement that puts
    the edge midpoints on the old surface (zero at the vertices, which are on it already); oriented outward."""
    from ..discretization.spaces import vector_p2
    from .surfaces import Surface

    mesh = result.mesh
    mesh.UnsetDeformation()
    disp = ngs.GridFunction(vector_p2(mesh), "displacement")
    ev = result.edges
    flat_mid = 0.5 * (result.points[ev[:, 0]] + result.points[ev[:, 1]])
    set_p2_nodal(disp, np.zeros_like(result.points), result.midpoints - flat_mid, ev)
    mesh.SetDeformation(disp)
    surf = Surface(mesh, disp, 1.0, "remeshed", dict(meta or {}))
    if surf.volume() < 0:
        surf.orientation = -1.0
    return surf


def reference_surface(points: np.ndarray, triangles: np.ndarray, orientation: float = 1.0):
    """The remeshed surface of a checkpoint: the flat reference mesh (``mesh_points``, ``mesh_triangles``) with a
    zero displacement, which the checkpoint's displacement then replaces."""
    from ..discretization.spaces import vector_p2
    from .meshfile import ngsolve_surface_mesh
    from .surfaces import Surface

    mesh = ngsolve_surface_mesh(points, triangles)
    disp = ngs.GridFunction(vector_p2(mesh), "displacement")
    mesh.SetDeformation(disp)
    return Surface(mesh, disp, float(orientation), "remeshed",
                   {"reference_points": np.asarray(points), "reference_triangles": np.asarray(triangles)})
