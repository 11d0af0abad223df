"""Read, check and orient closed triangulated surfaces from mesh files (STL, OBJ, PLY, VTU, Gmsh, ...).

The reader accepts any format meshio understands, merges coincident points (STL stores every
triangle separately), drops unused points and orients all triangles consistently with outward
normals.  The surface must be a single closed, orientable, edge- and vertex-manifold triangulation
without degenerate triangles; any other input raises :class:`SurfaceFileError` with a one-line
message that starts with the file name and says what is wrong.

Orientation convention: a triangle ``(p0, p1, p2)`` has the normal ``(p1 - p0) x (p2 - p0)``
(right-hand rule), and outward orientation means positive signed volume
``1/6 sum p0 . (p1 x p2)``.  NGSolve's ``specialcf.normal(3)`` on a netgen ``Element2D`` with the
vertices in this order is the same right-hand-rule normal (checked empirically with NGSolve
6.2.2608: ``Integrate(x . n, mesh, BND) / 3`` equals the positive enclosed volume), so
:func:`mesh_from_file` passes the triangles to netgen unchanged and ``specialcf.normal(3)``
points outward.
"""
from __future__ import annotations

import contextlib
import io
import os
import warnings
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

if TYPE_CHECKING:  # pragma: no cover
    import ngsolve

__all__ = [
    "SurfaceFileError",
    "read_triangulation",
    "validate_triangulation",
    "orient_triangulation",
    "ngsolve_surface_mesh",
    "mesh_from_file",
]

#: Points closer than this times the bounding-box diagonal are merged.
MERGE_TOLERANCE = 1e-10
#: A triangle is degenerate if its area is below this times its longest edge squared.
DEGENERATE_TOLERANCE = 1e-12
#: A closed surface must enclose more than this times the bounding-box diagonal cubed.
VOLUME_TOLERANCE = 1e-12

_MAX_REASON = 160  # characters of a meshio error kept in our message


class SurfaceFileError(ValueError):
    """One-line message naming the file and what is wrong.

    Raised for missing or unreadable files and for triangulations that are not a single closed,
    orientable, manifold surface made of non-degenerate triangles.  The message has the form
    ``"mesh file 'name.stl': <problem>"`` (or ``"<name>: <problem>"`` from
    :func:`validate_triangulation`).
    """


def _fail(name: str, problem: str) -> SurfaceFileError:
    """Build a :class:`SurfaceFileError` with a single-line message ``"<name>: <problem>"``."""
    return SurfaceFileError(" ".join(f"{name}: {problem}".split()))


def _where(x: np.ndarray) -> str:
    """Short coordinate string for locating a problem, e.g. ``(0.1, 0, -2.5)``."""
    return "(" + ", ".join(f"{float(c):.6g}" for c in x) + ")"


def _plural(k: int, word: str) -> str:
    return f"{k} {word}" if k == 1 else f"{k} {word}s"


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
def _meshio_read(path: str, name: str):
    """``meshio.read`` with its console output silenced and every failure turned into our error.

    meshio prints reader errors and calls ``sys.exit(1)`` when no reader for the extension
    succeeds, so ``SystemExit`` is caught as well and the printed text is used as the reason.
    """
    import meshio

    out = io.StringIO()
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            warnings.simplefilter("ignore")
            return meshio.read(path)
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - any reader failure means "unreadable"
        text = str(exc) if not isinstance(exc, SystemExit) else ""
        if not text.strip():
            text = out.getvalue()
        reason = " ".join(text.split()) or "no details"
        if not isinstance(exc, SystemExit):
            reason = f"{type(exc).__name__}: {reason}"
        if len(reason) > _MAX_REASON:
            reason = reason[: _MAX_REASON - 3] + "..."
        raise _fail(name, f"unreadable or unknown format (meshio: {reason})") from None


def _is_ignored_cell(cell_type: str) -> bool:
    """Vertex and line cells (e.g. Gmsh feature lines) carry no surface and are skipped."""
    return cell_type == "vertex" or cell_type.startswith("line")


def _merge_points(points: np.ndarray, triangles: np.ndarray, tol: float):
    """Merge points closer than ``tol`` (transitively) and remove points used by no triangle."""
    # exact duplicates first (cheap, and the common STL case), then near-coincident ones;
    # points keep the order of their first appearance in the file
    order = np.lexsort(points.T[::-1])  # stable: each run of equal points starts at its first index
    srt = points[order]
    starts = np.concatenate([[True], np.any(srt[1:] != srt[:-1], axis=1)])
    first = order[starts]  # first file index of each distinct point, in sorted order
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    label = np.empty(len(points), dtype=np.int64)
    label[order] = rank[np.cumsum(starts) - 1]
    points, triangles = points[np.sort(first)], label[triangles]
    if tol > 0 and len(points) > 1:
        pairs = cKDTree(points).query_pairs(r=tol, output_type="ndarray")
        if len(pairs):
            n = len(points)
            graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
            _, labels = connected_components(graph, directed=False)
            _, first = np.unique(labels, return_index=True)  # one representative per cluster
            points, triangles = points[first], labels[triangles]
    used, triangles = np.unique(triangles, return_inverse=True)
    return points[used], triangles.reshape(-1, 3)


def read_triangulation(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a closed triangulated surface from a mesh file.

    Parameters
    ----------
    path : str or os.PathLike
        Any surface format meshio reads (STL, OBJ, PLY, OFF, VTK/VTU, Gmsh ``.msh``, ...).
        Vertex and line cells are ignored; all other cells must be linear triangles.

    Returns
    -------
    points : numpy.ndarray
        ``(n, 3)`` float64 coordinates, coincident points merged (relative tolerance
        :data:`MERGE_TOLERANCE` of the bounding-box diagonal) and unused points removed.
    triangles : numpy.ndarray
        ``(m, 3)`` int64 point indices, oriented consistently with outward normals
        (positive signed volume, see the module docstring).

    Raises
    ------
    SurfaceFileError
        If the file does not exist or cannot be read, contains no triangles or non-triangle
        surface/volume cells, or the triangulation fails :func:`validate_triangulation`
        (orienting requires a valid surface).
    """
    path_str = os.fspath(path)
    name = f"mesh file '{path_str}'"
    if not os.path.exists(path_str):
        raise _fail(name, "does not exist")
    if not os.path.isfile(path_str):
        raise _fail(name, "is not a regular file")
    mesh = _meshio_read(path_str, name)

    blocks = []
    for block in mesh.cells:
        if block.type == "triangle":
            blocks.append(np.asarray(block.data).reshape(-1, 3))
        elif not _is_ignored_cell(block.type) and len(block.data):
            raise _fail(name, f"only triangles allowed, found {_plural(len(block.data), block.type + ' cell')}")
    triangles = np.concatenate(blocks) if blocks else np.empty((0, 3), dtype=np.int64)
    if len(triangles) == 0:
        raise _fail(name, "contains no triangles")

    points = np.asarray(mesh.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise _fail(name, f"points must have 2 or 3 coordinates, got array of shape {points.shape}")
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    triangles = triangles.astype(np.int64, copy=False)
    _check_arrays(points, triangles, name)  # index range and finiteness before merging

    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    points, triangles = _merge_points(points, triangles, MERGE_TOLERANCE * diag)
    return points, orient_triangulation(points, triangles, name=name)


# --------------------------------------------------------------------------------------------
# validation and orientation
# --------------------------------------------------------------------------------------------
def _check_arrays(points: np.ndarray, triangles: np.ndarray, name: str) -> None:
    """Shapes, dtypes, finite coordinates and index range."""
    if points.ndim != 2 or points.shape[1] != 3:
        raise _fail(name, f"points must have shape (n, 3), got {points.shape}")
    if triangles.ndim != 2 or triangles.shape[1] != 3:
        raise _fail(name, f"triangles must have shape (m, 3), got {triangles.shape}")
    if len(triangles) == 0:
        raise _fail(name, "contains no triangles")
    if not np.issubdtype(triangles.dtype, np.integer):
        raise _fail(name, f"triangle indices must be integers, got dtype {triangles.dtype}")
    if not np.all(np.isfinite(points)):
        n_bad = int((~np.isfinite(points).all(axis=1)).sum())
        raise _fail(name, f"{_plural(n_bad, 'point')} with non-finite coordinates")
    lo, hi = int(triangles.min()), int(triangles.max())
    if lo < 0 or hi >= len(points):
        bad = lo if lo < 0 else hi
        raise _fail(name, f"triangle refers to point {bad}, but there are only {len(points)} points")


def _analyse(points, triangles, name: str) -> np.ndarray:
    """Check a triangulation and return per-triangle flips giving a consistent orientation.

    Returns a boolean array ``flip`` such that reversing the triangles ``triangles[flip]`` makes
    the surface consistently and outward oriented.  Raises :class:`SurfaceFileError` on the first
    problem found.  All steps are vectorised (numpy sorting and ``scipy.sparse.csgraph``).
    """
    points = np.asarray(points, dtype=np.float64)
    triangles = np.asarray(triangles)
    _check_arrays(points, triangles, name)
    tri = triangles.astype(np.int64, copy=False)
    m = len(tri)
    p0, p1, p2 = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]

    # degenerate (zero-area) triangles, relative to the longest edge so slivers are caught too
    area2 = np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)
    longest2 = np.max([((p1 - p0) ** 2).sum(1), ((p2 - p1) ** 2).sum(1), ((p0 - p2) ** 2).sum(1)], axis=0)
    degenerate = area2 <= 2 * DEGENERATE_TOLERANCE * longest2
    degenerate |= (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 2] == tri[:, 0])
    if degenerate.any():
        i = int(np.flatnonzero(degenerate)[0])
        raise _fail(name, f"{_plural(int(degenerate.sum()), 'degenerate (zero-area) triangle')}, "
                          f"e.g. near {_where((p0[i] + p1[i] + p2[i]) / 3)}")

    # duplicate triangles (same three vertices); a doubled triangle alone would look "closed"
    st = np.sort(tri, axis=1)
    st = st[np.lexsort(st.T[::-1])]
    n_dup = int(np.all(st[1:] == st[:-1], axis=1).sum())
    if n_dup:
        raise _fail(name, f"not manifold: {_plural(n_dup, 'duplicate triangle')} "
                          "(same three vertices as another triangle)")

    # half-edges h = 3*t + j run from tri[t, j] to tri[t, (j+1) % 3]; group them by undirected edge
    src = tri.reshape(-1)
    dst = np.roll(tri, -1, axis=1).reshape(-1)
    n = int(tri.max()) + 1
    key = np.minimum(src, dst) * n + np.maximum(src, dst)
    _, edge_of, edge_count = np.unique(key, return_inverse=True, return_counts=True)
    edge_of = edge_of.reshape(-1)
    half_count = edge_count[edge_of]
    n_open = int((edge_count == 1).sum())
    open_msg = f"{_plural(n_open, 'boundary edge')} (each edge must be shared by exactly 2 triangles)"
    if (edge_count > 2).any():
        h = int(np.flatnonzero(half_count > 2)[0])
        extra = f"; also not closed: {_plural(n_open, 'boundary edge')}" if n_open else ""
        raise _fail(name, f"not manifold: {_plural(int((edge_count > 2).sum()), 'edge')} shared by more than "
                          f"2 triangles, e.g. near {_where((points[src[h]] + points[dst[h]]) / 2)}{extra}")
    if n_open:
        h = int(np.flatnonzero(half_count == 1)[0])
        raise _fail(name, f"not closed: {open_msg}, e.g. near {_where((points[src[h]] + points[dst[h]]) / 2)}")

    # now every edge has exactly two half-edges h1, h2 (in triangles t1, t2)
    h1, h2 = np.argsort(edge_of, kind="stable").reshape(-1, 2).T
    t1, t2 = h1 // 3, h2 // 3
    nxt1, nxt2 = 3 * t1 + (h1 + 1) % 3, 3 * t2 + (h2 + 1) % 3
    same_dir = src[h1] == src[h2]  # both triangles traverse the edge the same way: orientation clash

    # vertex manifoldness: corners (vertex, triangle) -- corner id = half-edge id, vertex = src --
    # are linked across each edge; a manifold vertex has all its corners in one fan
    a = np.concatenate([h1, nxt1])
    b = np.concatenate([np.where(same_dir, h2, nxt2), np.where(same_dir, nxt2, h2)])
    corners = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(3 * m, 3 * m))
    n_fans, fan = connected_components(corners, directed=False)
    vertices = np.unique(src)
    if n_fans != len(vertices):
        fan_vertex = np.unique(src * n_fans + fan) // n_fans  # one entry per (vertex, fan) pair
        bad = np.flatnonzero(np.bincount(fan_vertex, minlength=n) > 1)
        what = "1 vertex" if len(bad) == 1 else f"{len(bad)} vertices"
        raise _fail(name, f"not manifold: {what} where "
                          f"separate sheets touch (triangles around it form more than one fan), "
                          f"e.g. at {_where(points[bad[0]])}")

    # connected components of the triangle adjacency graph
    adj = sp.coo_matrix((np.ones(len(t1)), (t1, t2)), shape=(m, m))
    n_comp, _ = connected_components(adj, directed=False)
    if n_comp != 1:
        raise _fail(name, f"{n_comp} connected components; exactly one closed surface is required")

    # orientability: on the orientation double cover (node t = triangle t as given, node m + t =
    # triangle t reversed) an edge links equally oriented copies if the triangles traverse the
    # shared edge in opposite directions; the surface is orientable iff the cover has two sheets
    cross = same_dir.astype(np.int64) * m
    ca = np.concatenate([t1, t1 + m])
    cb = np.concatenate([t2 + cross, t2 + m - cross])
    cover = sp.coo_matrix((np.ones(len(ca)), (ca, cb)), shape=(2 * m, 2 * m))
    _, sheet = connected_components(cover, directed=False)
    if np.any(sheet[:m] == sheet[m:]):
        raise _fail(name, "not orientable: triangles cannot be oriented consistently "
                          "(e.g. a Moebius band or projective plane)")
    flip = sheet[:m] > sheet[m:]  # pick the sheet with the smaller label

    # outward: positive signed volume (points centred to limit cancellation)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    q0, q1, q2 = p0 - centre, p1 - centre, p2 - centre
    sign = np.where(flip, -1.0, 1.0)
    volume = float((sign * np.einsum("ij,ij->i", q0, np.cross(q1, q2))).sum()) / 6.0
    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    if abs(volume) <= VOLUME_TOLERANCE * diag**3:
        raise _fail(name, f"encloses no volume (|V| = {abs(volume):.3g}; flat or self-overlapping surface)")
    if volume < 0:
        flip = ~flip
    return flip


def validate_triangulation(points, triangles, name="surface") -> None:
    """Check that a triangulation is a single closed orientable manifold surface.

    The orientation of the input triangles does not matter (only orientability is required);
    use :func:`orient_triangulation` to obtain outward-oriented triangles.

    Parameters
    ----------
    points : array_like
        ``(n, 3)`` coordinates.
    triangles : array_like
        ``(m, 3)`` integer point indices.
    name : str, optional
        Prefix of the error message (e.g. ``"mesh file 'cell.stl'"``).

    Raises
    ------
    SurfaceFileError
        With message ``"<name>: <problem>"``, where the problem is one of: no triangles,
        bad shapes or indices, non-finite coordinates, degenerate (zero-area) triangles,
        duplicate triangles, "not closed" (edges used by one triangle), "not manifold" (edges
        used by more than two triangles, or vertices where several sheets touch),
        more than one connected component, "not orientable", or zero enclosed volume.

    Notes
    -----
    Fully vectorised: edge counting by ``numpy.unique`` on sorted vertex pairs, fan,
    component and orientation checks by ``scipy.sparse.csgraph.connected_components``
    (about a second for 200k triangles).
    """
    _analyse(points, triangles, name)


def orient_triangulation(points, triangles, name="surface") -> np.ndarray:
    """Return the triangles of a valid surface oriented consistently with outward normals.

    Parameters
    ----------
    points : array_like
        ``(n, 3)`` coordinates.
    triangles : array_like
        ``(m, 3)`` integer point indices in any (possibly inconsistent) orientation.
    name : str, optional
        Prefix of error messages.

    Returns
    -------
    numpy.ndarray
        ``(m, 3)`` int64 copy of ``triangles`` with some triangles reversed so that the signed
        volume ``1/6 sum p0 . (p1 x p2)`` is positive and neighbours agree.

    Raises
    ------
    SurfaceFileError
        If :func:`validate_triangulation` fails.
    """
    flip = _analyse(points, triangles, name)
    tri = np.array(triangles, dtype=np.int64)
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return tri


# --------------------------------------------------------------------------------------------
# NGSolve mesh
# --------------------------------------------------------------------------------------------
def ngsolve_surface_mesh(points, triangles, bc="surface") -> "ngsolve.Mesh":
    """Build a pure surface :class:`ngsolve.Mesh` (only boundary elements) from a triangulation.

    Parameters
    ----------
    points : array_like
        ``(n, 3)`` coordinates.
    triangles : array_like
        ``(m, 3)`` 0-based point indices, assumed valid and oriented (e.g. from
        :func:`read_triangulation`); NGSolve's ``specialcf.normal(3)`` is then
        ``(p1 - p0) x (p2 - p0)`` normalised, i.e. outward.
    bc : str, optional
        Boundary condition name of the single face descriptor.

    Returns
    -------
    ngsolve.Mesh
        Mesh with ``dim == 3``, one face descriptor (``surfnr=1, domin=1, domout=0, bc=1``) and
        one ``Element2D`` per triangle.
    """
    import ngsolve
    from netgen.meshing import Element2D, FaceDescriptor, Mesh, MeshPoint, Pnt

    pts = np.ascontiguousarray(points, dtype=np.float64)
    tri = np.ascontiguousarray(triangles, dtype=np.int32)
    ngmesh = Mesh(dim=3)
    fd = ngmesh.Add(FaceDescriptor(surfnr=1, domin=1, domout=0, bc=1))
    if hasattr(ngmesh, "AddPoints") and hasattr(ngmesh, "AddElements"):
        ngmesh.AddPoints(pts)  # fast bulk insertion (point ids 1..n in order)
        ngmesh.AddElements(dim=2, index=fd, data=tri, base=0)
    else:  # pragma: no cover - older netgen
        pids = [ngmesh.Add(MeshPoint(Pnt(*p))) for p in pts]
        for t in tri:
            ngmesh.Add(Element2D(fd, [pids[i] for i in t]))
    ngmesh.SetBCName(0, bc)
    return ngsolve.Mesh(ngmesh)


def mesh_from_file(path) -> "ngsolve.Mesh":
    """Read, validate and orient a surface file and return it as an NGSolve surface mesh.

    Parameters
    ----------
    path : str or os.PathLike
        Mesh file, see :func:`read_triangulation`.

    Returns
    -------
    ngsolve.Mesh
        Pure surface mesh (boundary name ``"surface"``) whose ``specialcf.normal(3)`` points
        outward.

    Raises
    ------
    SurfaceFileError
        If the file is missing, unreadable or not a single closed orientable manifold
        triangulated surface.
    """
    points, triangles = read_triangulation(path)  # validates and orients
    return ngsolve_surface_mesh(points, triangles)
