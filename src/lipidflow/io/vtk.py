"""The ParaView series ``fields.pvd`` + ``fields_<step>.vtu`` on the deformed surface.

Every surface element is one VTK_QUADRATIC_TRIANGLE (meshio ``triangle6``) on nodes shared with its neighbours:
one node per mesh vertex and one per mesh edge, at the deformed curved surface's reference vertices and edge
midpoints. The element map of Γ_h (``mesh.Curve(2)`` plus the P2 displacement) is quadratic, so the quadratic
cells reproduce the surface exactly and the P2 fields are exact at the nodes. ``subdivision = 0`` writes
linear VTK_TRIANGLE cells on the mesh vertices only.
"""
from __future__ import annotations

from pathlib import Path

import meshio
import ngsolve as ngs
import numpy as np

from .files import atomic_path, atomic_write_text

__all__ = ["VTKSeries", "surface_nodes", "evaluate_at_nodes"]

#: NGSolve's reference triangle: vertex 0 at (1, 0), vertex 1 at (0, 1), vertex 2 at (0, 0) (asserted in
#: tests/unit/test_vtk_output.py). VTK's quadratic triangle: corners 0, 1, 2, then mid(0,1), mid(1,2), mid(2,0).
_CORNERS = [(1.0, 0.0), (0.0, 1.0), (0.0, 0.0)]
_MIDPOINTS = [(0.5, 0.5), (0.0, 0.5), (0.5, 0.0)]
_EDGES = np.array([[0, 1], [1, 2], [2, 0]])       # local corner pairs of the mid-edge nodes, in VTK order
_CELL_TYPE = {0: "triangle", 1: "triangle6"}
_REL_TOL = 1e-8                                   # allowed spread of a shared node's copies, relative to the size


def _reference_points(subdivision: int) -> list[tuple[float, float]]:
    return _CORNERS + (_MIDPOINTS if subdivision == 1 else [])


def surface_nodes(mesh: ngs.Mesh, subdivision: int = 1) -> tuple[np.ndarray, int]:
    """Shared node numbers of the VTK cells of a pure surface mesh.

    Parameters
    ----------
    mesh : ngsolve.Mesh
        Pure surface mesh (its elements are ``BND`` triangles).
    subdivision : int
        1: six nodes per element (corners, then the midpoints of the edges (0,1), (1,2), (2,0)); 0: the three
        corners.

    Returns
    -------
    cells : numpy.ndarray
        Node numbers, shape (n_elements, 6) or (n_elements, 3), rows in the order of
        ``mesh.MapToAllElements(..., BND)`` and columns in the order of :func:`_reference_points`.
    n_nodes : int
        Number of distinct nodes: the mesh vertices used by an element (numbered first, in increasing vertex
        number), then (subdivision 1) one per mesh edge.

    Notes
    -----
    A corner is numbered by its global vertex (``el.vertices``), an edge midpoint by the sorted pair of its
    end vertices, so the numbering is independent of the deformation. One Python loop over the elements reads
    the vertex numbers (topology only; the caller caches it).
    """
    verts = np.array([[v.nr for v in el.vertices] for el in mesh.Elements(ngs.BND)], dtype=np.int64)
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise ValueError("the VTK output needs a surface mesh of triangles")
    used, corner = np.unique(verts, return_inverse=True)
    corner = corner.reshape(verts.shape)
    if subdivision == 0:
        return corner, len(used)
    pairs = np.sort(verts[:, _EDGES], axis=2).reshape(-1, 2)              # (n_elements · 3, 2)
    edges, edge = np.unique(pairs, axis=0, return_inverse=True)
    cells = np.hstack([corner, len(used) + edge.reshape(-1, 3)])
    return cells, len(used) + len(edges)


def _node_mean(values: np.ndarray, node: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Mean of the rows of ``values`` (n_copies, k) over the copies of each node."""
    out = np.empty((len(counts), values.shape[1]))
    for k in range(values.shape[1]):
        out[:, k] = np.bincount(node, weights=values[:, k], minlength=len(counts))
    return out / counts[:, None]


def evaluate_at_nodes(mesh: ngs.Mesh, fields: dict, cells: np.ndarray, n_nodes: int,
                      subdivision: int = 1) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Positions of the deformed surface and the fields at the shared nodes.

    Parameters
    ----------
    mesh : ngsolve.Mesh
        Pure surface mesh with its active deformation (``x, y, z`` are the deformed coordinates).
    fields : dict
        Name → scalar or vector CoefficientFunction (e.g. GridFunctions; evaluated, their DOFs are never read).
    cells, n_nodes : numpy.ndarray, int
        From :func:`surface_nodes` with the same ``subdivision``.
    subdivision : int
        1: corners and edge midpoints; 0: corners.

    Returns
    -------
    points : numpy.ndarray
        Shape (n_nodes, 3).
    values : dict
        Name → (n_nodes,) for a scalar field, (n_nodes, dim) for a vector field. Where a field is
        discontinuous across elements, the mean of the element values at the node.

    Raises
    ------
    RuntimeError
        If the copies of a node in its elements are more than 1e-8 · (size of the surface) apart: the node
        numbering does not match the reference points (an ordering bug), never a property of the run.
    """
    ref = _reference_points(subdivision)
    ir = ngs.IntegrationRule(points=ref, weights=[0.0] * len(ref))
    mips = mesh.MapToAllElements(ir, ngs.BND)
    names, cfs = list(fields), list(fields.values())
    dims = [int(cf.dim) for cf in cfs]
    allv = np.asarray(ngs.CF((ngs.x, ngs.y, ngs.z, *cfs))(mips), dtype=float)  # one evaluation of everything
    allv = allv.reshape(cells.size, 3 + sum(dims))
    node = cells.ravel()
    counts = np.bincount(node, minlength=n_nodes).astype(float)
    if (counts == 0).any():
        raise RuntimeError("VTK output: a node belongs to no element")
    mean = _node_mean(allv, node, counts)
    points = mean[:, :3]
    scale = max(float(np.ptp(points, axis=0).max()), float(np.abs(points).max()), 1e-300)
    spread = float(np.linalg.norm(allv[:, :3] - points[node], axis=1).max())
    if spread > _REL_TOL * scale:
        raise RuntimeError(f"VTK output: the copies of a shared node are {spread:.3g} apart (size {scale:.3g}): "
                           "the node numbering does not match NGSolve's reference element")
    values, col = {}, 3
    for name, dim in zip(names, dims):
        v = mean[:, col:col + dim]
        values[name] = v[:, 0].copy() if dim == 1 else v.copy()
        col += dim
    return points, values


class VTKSeries:
    """Frames of the given fields (V, p̃, H, the extra fields, K_h) on the deformed surface.

    Each frame is written under a temporary name and renamed; the .pvd index is rewritten atomically, so a
    kill never leaves a broken series, and a resumed run continues it (``frames`` from the checkpoint).

    Parameters
    ----------
    mesh : ngsolve.Mesh
        Pure surface mesh with the surface's displacement as its active deformation.
    fields : dict
        Name → CoefficientFunction (scalars and 3-vectors); the names are the VTK array names.
    folder : pathlib.Path
        Where ``fields.pvd`` and the frames go (created).
    subdivision : int
        1 (default): one VTK_QUADRATIC_TRIANGLE per element on shared vertex and edge-midpoint nodes (exact
        for the P2 geometry and fields); 0: one VTK_TRIANGLE per element on the shared mesh vertices.
    frames : list of (float, str), optional
        The (t, file name) of the frames already in the series (a resumed run); frames on disk not listed are
        removed.
    """

    def __init__(self, mesh, fields: dict, folder: Path, subdivision: int = 1, frames=None):
        if subdivision not in (0, 1):
            raise ValueError(f"vtk subdivision must be 0 (linear) or 1 (quadratic), got {subdivision}")
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.mesh, self.fields, self.subdivision = mesh, fields, subdivision
        self.frames: list[tuple[float, str]] = [tuple(f) for f in (frames or [])]
        self._topology = None
        keep = {name for _, name in self.frames}
        for f in self.folder.glob("fields_*.vtu"):  # frames past the checkpoint of a resumed run
            if f.name not in keep:
                f.unlink()

    def topology(self) -> tuple[np.ndarray, int]:
        """``(cells, n_nodes)`` of :func:`surface_nodes` (cached; recomputed if the element count changes)."""
        ne = self.mesh.GetNE(ngs.BND)
        if self._topology is None or len(self._topology[0]) != ne:
            self._topology = surface_nodes(self.mesh, self.subdivision)
        return self._topology

    def write(self, t: float, step: int) -> None:
        """Write the frame ``fields_<step>.vtu`` at time ``t`` and list it in ``fields.pvd``."""
        name = f"fields_{step:07d}"
        cells, n_nodes = self.topology()
        points, values = evaluate_at_nodes(self.mesh, self.fields, cells, n_nodes, self.subdivision)
        grid = meshio.Mesh(points, [(_CELL_TYPE[self.subdivision], cells)], point_data=values)
        with atomic_path(self.folder / f"{name}.vtu", suffix=".vtu") as tmp:
            meshio.write(tmp, grid, file_format="vtu")
        self.frames.append((t, f"{name}.vtu"))
        body = "".join(f'<DataSet timestep="{tt!r}" file="{fn}"/>\n' for tt, fn in self.frames)
        atomic_write_text(self.folder / "fields.pvd", '<?xml version="1.0"?>\n<VTKFile type="Collection" '
                          f'version="0.1">\n<Collection>\n{body}</Collection>\n</VTKFile>\n')
