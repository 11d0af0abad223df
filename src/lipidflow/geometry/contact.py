"""Self-contact and self-intersection of a closed membrane surface (issue 22).

Issue 22: "Detect contact and self-intersection every step ... non-neighbouring parts closer than a fraction of h
with opposing normals". A closed surface moved by its own flow can bring two sheets of the membrane together (the
two dimples of a discocyte meeting at the axis) or push them through each other; neither the P2 surface nor the
solver sees that (the surface stays a valid mesh, it just is no longer embedded). This module measures it on sample
points of the surface:

* **candidates**: pairs of sample points closer than ``search * h`` (a k-d tree in (x, ν) space that skips
  the pairs with near-parallel normals, i.e. the surface's own neighbourhood);
* **non-neighbours**: their elements are more than ``rings`` vertex rings apart (points of one element, or of
  elements around a shared vertex, are always close: that is the surface itself, not contact);
* **opposing normals**: ν_i · ν_j < −1/2 (two sheets facing each other; stacked layers of a fold with parallel
  normals are not two sheets meeting), and the separation d = x_j − x_i along the normals consistent with two
  sheets: facing from outside the membrane (d·ν_i ≥ 0 ≥ d·ν_j, the enclosed volume behind each sheet) or passed
  through each other (d·ν_i ≤ 0 ≤ d·ν_j, self-intersection). Both count as contact.

Contact is a pair of such points closer than ``fraction * h``. :func:`sheet_distance` is numpy/scipy only (testable
without NGSolve); :func:`surface_samples` and :func:`surface_contact` take a :class:`~.surfaces.Surface`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

__all__ = ["ContactReport", "sheet_distance", "element_neighbours", "surface_samples", "surface_contact",
           "SAMPLE_POINTS", "OPPOSING"]

#: reference coordinates of the samples of a (curved P2) triangle: corners, edge midpoints, centroid
SAMPLE_POINTS = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.5, 0.0), (0.5, 0.5), (0.0, 0.5), (1 / 3, 1 / 3)]

#: ν_i · ν_j below this: the normals oppose (more than 120° apart)
OPPOSING = -0.5


@dataclass
class ContactReport:
    """The closest approach of two non-neighbouring sheets of a surface (:func:`sheet_distance`).

    Parameters
    ----------
    min_distance : float
        Smallest distance between non-neighbouring sample points with opposing normals (facing or passed through
        each other); ``inf`` if there is no such pair within the search radius.
    pairs : int
        Number of such pairs closer than ``fraction * h`` (sample pairs: a mesh vertex is sampled once per
        element around it).
    location : tuple of float or None
        Midpoint of the closest pair, or None if there is none.
    """

    min_distance: float
    pairs: int
    location: tuple[float, float, float] | None

    def touching(self) -> bool:
        """Whether two sheets are in contact (or intersect): some pair is closer than ``fraction * h``."""
        return self.pairs > 0


def element_neighbours(triangles, rings: int = 2) -> sp.csr_matrix:
    """Elements within ``rings`` vertex rings of each other: boolean (m, m) sparse matrix, diagonal included.

    Parameters
    ----------
    triangles : array_like of int, shape (m, 3)
        Vertex indices of the elements.
    rings : int, default 2
        0: an element is its own only neighbour; 1: elements sharing a vertex; k: k steps of vertex sharing.

    Returns
    -------
    scipy.sparse.csr_matrix
        Boolean, sorted indices (fast ``[rows, cols]`` look-ups).
    """
    tri = np.asarray(triangles, dtype=np.int64)
    if tri.ndim != 2 or tri.shape[1] != 3:
        raise ValueError(f"triangles must have shape (m, 3) (got {tri.shape})")
    if rings < 0:
        raise ValueError(f"rings must be >= 0 (got {rings})")
    m = tri.shape[0]
    nv = int(tri.max()) + 1 if m else 0
    # element-vertex incidence E: (E Eᵀ)_ab > 0 iff a and b share a vertex (a = b included)
    inc = sp.csr_matrix((np.ones(3 * m, dtype=np.int32), (np.repeat(np.arange(m), 3), tri.ravel())),
                        shape=(m, nv))
    step = (inc @ inc.T).astype(bool).astype(np.int32).tocsr()
    reach = sp.identity(m, dtype=np.int32, format="csr")
    for _ in range(rings):
        # back to 0/1 every step: counts of paths would only grow, the pattern is what matters
        reach = (reach @ step).astype(bool).astype(np.int32).tocsr()
    reach = reach.astype(bool).tocsr()
    reach.sort_indices()
    return reach


def sheet_distance(points, normals, element, triangles, h: float, fraction: float = 0.5, rings: int = 2,
                   search: float = 2.0) -> ContactReport:
    """Closest approach of non-neighbouring sheets with opposing normals; contact below ``fraction * h``.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Sample points on the surface.
    normals : array_like, shape (n, 3)
        Unit outward normals at the points.
    element : array_like of int, shape (n,)
        The element (row of ``triangles``) each point belongs to.
    triangles : array_like of int, shape (m, 3)
        Vertex indices of the elements: neighbourhood by shared vertices (:func:`element_neighbours`).
    h : float
        Length scale (mesh size), > 0.
    fraction : float, default 0.5
        Contact distance ``fraction * h``.
    rings : int, default 2
        Elements within this many vertex rings of each other are neighbours: their points are never contact.
    search : float, default 2.0
        Search radius ``search * h`` for candidate pairs; ``min_distance`` is inf if no pair lies within it.

    Returns
    -------
    ContactReport
        ``min_distance`` over all non-neighbouring, opposing-normal pairs (facing or intersecting) within the
        search radius; ``pairs`` of them closer than ``fraction * h``.

    Notes
    -----
    Pairs with ν_i·ν_j < −1/2 whose separation d = x_j − x_i satisfies (d·ν_i)(d·ν_j) ≤ 0: facing sheets
    (d·ν_i ≥ 0, j in front of i) and sheets passed through each other (d·ν_i ≤ 0). The mixed sign, both points in
    front of (or both behind) the other's sheet, is two sheets side by side at an angle, not across a gap.
    """
    x = np.asarray(points, dtype=float)
    nu = np.asarray(normals, dtype=float)
    el = np.asarray(element, dtype=np.int64)
    if x.ndim != 2 or x.shape[1] != 3 or nu.shape != x.shape or el.shape != (x.shape[0],):
        raise ValueError(f"points, normals must be (n, 3) and element (n,) (got {x.shape}, {nu.shape}, {el.shape})")
    if not h > 0:
        raise ValueError(f"h must be > 0 (got {h})")
    m = np.shape(triangles)[0]
    if el.size and (el.min() < 0 or el.max() >= m):
        raise ValueError(f"element numbers must be in [0, {m}) (rows of triangles)")
    if search < fraction:
        raise ValueError(f"search ({search}) must be >= fraction ({fraction}): contact pairs must be found")
    none = ContactReport(float("inf"), 0, None)
    if x.shape[0] < 2:
        return none
    length = np.linalg.norm(nu, axis=1, keepdims=True)
    if not np.all(length > 0):
        raise ValueError("normals must be non-zero")
    nu = nu / length    # the candidate search below relies on |ν| = 1

    # Candidates in (x, s ν) space: |x_i − x_j| ≤ r and ν_i·ν_j < −1/2 (⇔ |ν_i + ν_j| < 1) imply
    # |(x_i, sν_i) − (x_j, −sν_j)|² < r² + s², so one k-d tree search of {(x, sν)} against {(x, −sν)} finds them
    # all. A plain search in x would return every pair of the surface's own neighbourhood (millions at 50k
    # points, their normals nearly parallel) only to drop them; this one returns (almost) only opposing pairs.
    r = search * h
    s = r
    fast = dict(leafsize=32, balanced_tree=False, compact_nodes=False)   # cheaper build, same answers
    plus = cKDTree(np.hstack([x, s * nu]), **fast)
    minus = cKDTree(np.hstack([x, -s * nu]), **fast)
    cand = plus.sparse_distance_matrix(minus, np.sqrt(r * r + s * s), output_type="ndarray")
    i, j = cand["i"], cand["j"]
    keep = i < j    # (i, j) and (j, i) are both found; i = j never is (|2sν| > the radius)
    i, j = i[keep], j[keep]

    # componentwise on (3, n) arrays: gathering rows of (n, 3) arrays for millions of pairs is several times slower
    xt, nt = np.ascontiguousarray(x.T), np.ascontiguousarray(nu.T)
    d = [xt[c][j] - xt[c][i] for c in range(3)]
    keep = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r * r) & (
        nt[0][i] * nt[0][j] + nt[1][i] * nt[1][j] + nt[2][i] * nt[2][j] < OPPOSING)
    i, j, d = i[keep], j[keep], [dc[keep] for dc in d]
    di = d[0] * nt[0][i] + d[1] * nt[1][i] + d[2] * nt[2][i]
    dj = d[0] * nt[0][j] + d[1] * nt[1][j] + d[2] * nt[2][j]
    keep = di * dj <= 0.0    # facing (d·ν_i ≥ 0 ≥ d·ν_j) or passed through (d·ν_i ≤ 0 ≤ d·ν_j)
    i, j, d = i[keep], j[keep], np.stack([dc[keep] for dc in d], axis=1)
    if i.size:
        # last: the only filter that needs the mesh topology
        near = element_neighbours(triangles, rings)
        keep = ~np.asarray(near[el[i], el[j]]).ravel()
        i, j, d = i[keep], j[keep], d[keep]
    if i.size == 0:
        return none

    dist = np.linalg.norm(d, axis=1)
    k = int(np.argmin(dist))
    mid = 0.5 * (x[i[k]] + x[j[k]])
    return ContactReport(float(dist[k]), int(np.count_nonzero(dist < fraction * h)),
                         (float(mid[0]), float(mid[1]), float(mid[2])))


def surface_samples(surface):
    """Sample points of a :class:`~.surfaces.Surface`: corners, edge midpoints and centroid of each curved element.

    Parameters
    ----------
    surface : lipidflow.geometry.surfaces.Surface
        The current (deformed) surface.

    Returns
    -------
    points : numpy.ndarray, shape (7 m, 3)
        Positions on Γ_h, grouped per element in element order (:data:`SAMPLE_POINTS`).
    normals : numpy.ndarray, shape (7 m, 3)
        Outward normals ν_h there (elementwise: a shared vertex has one normal per element).
    element : numpy.ndarray of int, shape (7 m,)
        The element of each point.
    triangles : numpy.ndarray of int, shape (m, 3)
        Vertex numbers of the elements.
    """
    import ngsolve as ngs  # lazily: the core of this module is numpy-only

    mesh = surface.mesh
    ir = ngs.IntegrationRule(SAMPLE_POINTS, [0.0] * len(SAMPLE_POINTS))
    pts = mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND)
    points = np.asarray(surface.position(pts)).reshape(-1, 3)
    normals = np.asarray(surface.normal(pts)).reshape(-1, 3)
    triangles = np.array([[v.nr for v in e.vertices] for e in mesh.Elements(ngs.BND)], dtype=np.int64)
    element = np.repeat(np.arange(triangles.shape[0]), len(SAMPLE_POINTS))
    if element.shape[0] != points.shape[0]:
        raise ValueError(f"{points.shape[0]} sample points for {triangles.shape[0]} elements: not all triangles?")
    return points, normals, element, triangles


def surface_contact(surface, h: float, fraction: float = 0.5, rings: int = 2) -> ContactReport:
    """:func:`sheet_distance` on the samples of a :class:`~.surfaces.Surface` (:func:`surface_samples`).

    Parameters
    ----------
    surface : lipidflow.geometry.surfaces.Surface
        The current surface.
    h : float
        Its mesh size.
    fraction : float, default 0.5
        Contact below ``fraction * h``.
    rings : int, default 2
        Neighbouring elements (within ``rings`` vertex rings) are excluded.

    Returns
    -------
    ContactReport
    """
    points, normals, element, triangles = surface_samples(surface)
    return sheet_distance(points, normals, element, triangles, h, fraction=fraction, rings=rings)
