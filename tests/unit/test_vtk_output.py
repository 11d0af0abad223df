"""The ParaView frames (io/vtk.py): one VTK_QUADRATIC_TRIANGLE per surface element on shared vertex and
edge-midpoint nodes, read back with VTK's own XML reader (what ParaView uses)."""
import xml.etree.ElementTree as ET
from pathlib import Path

import ngsolve as ngs
import numpy as np
import pytest

import lipidflow
from lipidflow.geometry.surfaces import unit_sphere_mesh
from lipidflow.io.vtk import VTKSeries, evaluate_at_nodes, surface_nodes

vtkIOXML = pytest.importorskip("vtkmodules.vtkIOXML", reason="the vtk package (ParaView's reader) is needed")
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
from vtkmodules.vtkFiltersCore import vtkConnectivityFilter  # noqa: E402

DEMO = Path(__file__).resolve().parents[2] / "examples" / "nsh_sym_demo.toml"
VTK_TRIANGLE, VTK_QUADRATIC_TRIANGLE = 5, 22
#: VTK's quadratic triangle in its parametric coordinates (r, s): corners (0,0), (1,0), (0,1), then the
#: midpoints of the edges (0,1), (1,2), (2,0)
_PARAM = np.array([(0, 0), (1, 0), (0, 1), (0.5, 0), (0.5, 0.5), (0, 0.5)])
#: NGSolve's reference points of the same six nodes (vertex 0 at (1, 0), 1 at (0, 1), 2 at (0, 0))
_NG_REF = [(1, 0), (0, 1), (0, 0), (0.5, 0.5), (0, 0.5), (0.5, 0)]


def read_vtu(path):
    """(points (n, 3), cells (m, k), cell types (m,), point data {name: array}) of a .vtu, read by VTK."""
    r = vtkIOXML.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    grid = r.GetOutput()
    pts = vtk_to_numpy(grid.GetPoints().GetData()).astype(float)
    types = np.array([grid.GetCellType(i) for i in range(grid.GetNumberOfCells())])
    conn = vtk_to_numpy(grid.GetCells().GetConnectivityArray())
    offs = vtk_to_numpy(grid.GetCells().GetOffsetsArray())
    k = np.diff(offs)
    assert (k == k[0]).all()
    pd = grid.GetPointData()
    data = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)).astype(float) for i in range(pd.GetNumberOfArrays())}
    return grid, pts, conn.reshape(-1, k[0]), types, data


def quadratic_area(pts, cells, n=8):
    """Area of the quadratic triangles: Σ ∫ |∂_r X × ∂_s X| with the six shape functions, by a collapsed
    (Duffy) n × n Gauss–Legendre rule (exact for polynomials of degree 2n − 1 ≥ 4)."""
    g, w = np.polynomial.legendre.leggauss(n)
    g, w = (g + 1) / 2, w / 2
    u, v = np.meshgrid(g, g, indexing="ij")
    r, s = u.ravel(), (v * (1 - u)).ravel()
    wt = np.outer(w, w).ravel() * (1 - u.ravel())                       # Jacobian of (u, v) -> (r, s)
    L0 = 1 - r - s
    dNr = np.stack([-(4 * L0 - 1), 4 * r - 1, 0 * r, 4 * (L0 - r), 4 * s, -4 * s], axis=1)    # (q, 6)
    dNs = np.stack([-(4 * L0 - 1), 0 * r, 4 * s - 1, -4 * r, 4 * r, 4 * (L0 - s)], axis=1)
    P = pts[cells]                                                       # (m, 6, 3)
    Xr, Xs = np.einsum("qa,mai->mqi", dNr, P), np.einsum("qa,mai->mqi", dNs, P)
    return float((np.linalg.norm(np.cross(Xr, Xs), axis=2) * wt).sum())


def flat_area(P):
    """Area of flat triangles P (m, 3, 3)."""
    return float(0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum())


def corner_topology(cells):
    """(#distinct corner points, corner edges as sorted pairs with their multiplicities)."""
    c = cells[:, :3]
    e = np.sort(np.stack([c[:, [0, 1]], c[:, [1, 2]], c[:, [2, 0]]], axis=1).reshape(-1, 2), axis=1)
    edges, mult = np.unique(e, axis=0, return_counts=True)
    return len(np.unique(c)), edges, mult


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A short NSH run on the l=5, m=3 perturbed sphere (a non-trivial P2 deformation), frames every 2 steps;
    the Simulation is kept (at its last step, where the last frame was written)."""
    out = tmp_path_factory.mktemp("vtk") / "r"
    cfg = lipidflow.load_config(DEMO, overrides={
        "surface.maxh": 0.4, "time.adaptive": False, "time.dt": 1e-2, "time.t_end": 0.04, "time.startup_levels": 0,
        "output.vtk_dt": None, "output.vtk_every": 2, "output.plot": False})
    sim = lipidflow.prepare_run(cfg, out)
    assert sim.run() == "finished"
    return sim, lipidflow.open_run(out)


def test_ngsolve_reference_triangle_vertex_order():
    """io/vtk.py's assumption: NGSolve's TRIG has vertex 0 at (1, 0), 1 at (0, 1), 2 at (0, 0) (el.vertices)."""
    mesh = unit_sphere_mesh(0.5)
    ir = ngs.IntegrationRule(points=[(1, 0), (0, 1), (0, 0)], weights=[0, 0, 0])
    X = np.asarray(ngs.CF((ngs.x, ngs.y, ngs.z))(mesh.MapToAllElements(ir, ngs.BND))).reshape(-1, 3, 3)
    verts = np.array([[v.nr for v in el.vertices] for el in mesh.Elements(ngs.BND)])
    coords = np.array([v.point for v in mesh.vertices])
    np.testing.assert_allclose(X, coords[verts], atol=1e-14)


def test_frames_are_one_closed_surface_of_quadratic_triangles(run):
    sim, res = run
    mesh = sim.surface.mesh
    files = sorted((res.path / "paraview").glob("fields_*.vtu"))
    grid, pts, cells, types, _ = read_vtu(files[-1])
    assert (types == VTK_QUADRATIC_TRIANGLE).all() and len(cells) == mesh.GetNE(ngs.BND)
    assert len(pts) == mesh.nv + mesh.nedge                       # one node per vertex and per edge
    conn = vtkConnectivityFilter()
    conn.SetInputData(grid)
    conn.SetExtractionModeToAllRegions()
    conn.Update()
    assert conn.GetNumberOfExtractedRegions() == 1
    V, edges, mult = corner_topology(cells)
    assert (mult == 2).all()                                      # no boundary (or non-manifold) edge
    assert V - len(edges) + len(cells) == 2 and V == mesh.nv and len(edges) == mesh.nedge
    mids, mmult = np.unique(cells[:, 3:], return_counts=True)
    assert len(mids) == mesh.nedge and (mmult == 2).all() and not set(mids) & set(cells[:, :3].ravel())
    # the mid-edge node k sits on the edge (k, k+1 mod 3): between its corners, not next to the third one
    P = pts[cells]
    for k in range(3):
        a, b, c = P[:, k], P[:, (k + 1) % 3], P[:, (k + 2) % 3]
        assert (np.linalg.norm(P[:, 3 + k] - (a + b) / 2, axis=1) < np.linalg.norm(P[:, 3 + k] - c, axis=1)).all()
    # consistently outward (ParaView's normals and back-face culling): the surface is a radial graph about its
    # centroid, where X·ν > 0 everywhere
    n = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    assert (np.einsum("ij,ij->i", n, P[:, :3].mean(axis=1) - pts.mean(axis=0)) > 0).all()


def test_quadratic_cells_have_the_area_of_the_run(run):
    """Quadratic cells: the run's area (energy.csv at the frame's step) to 1e-4; the corner-only flat triangles
    and the 4 flat sub-triangles per element (what NGSolve's VTKOutput(subdivision=1) drew) miss it by > 1e-3."""
    sim, res = run
    files = sorted((res.path / "paraview").glob("fields_*.vtu"))
    step = int(files[-1].stem.split("_")[1])
    e = res.energy
    A_run = float(e.loc[e["step"] == step, "area"].iloc[-1])
    assert step == sim.clock.step and A_run == pytest.approx(sim.diagnostics["area"], rel=1e-12)
    _, pts, cells, _, _ = read_vtu(files[-1])
    A = quadratic_area(pts, cells)
    assert abs(A / A_run - 1) < 1e-4
    assert abs(flat_area(pts[cells[:, :3]]) / A_run - 1) > 1e-3
    sub = cells[:, [[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]]].reshape(-1, 3)
    assert abs(flat_area(pts[sub]) / A_run - 1) > 1e-3
    A0 = float(e.loc[e["step"] == 0, "area"].iloc[0])             # and the first frame (the initial surface)
    _, pts0, cells0, _, _ = read_vtu(files[0])
    assert abs(quadratic_area(pts0, cells0) / A0 - 1) < 1e-4


def test_point_fields_are_the_simulation_fields_at_the_nodes(run):
    """Every field of the state, at the six nodes of every cell, equals the simulation's field evaluated at
    NGSolve's reference vertices and edge midpoints of that element (and so do the positions)."""
    sim, res = run
    fields = sim.state.output_fields()
    _, pts, cells, _, data = read_vtu(sorted((res.path / "paraview").glob("fields_*.vtu"))[-1])
    assert set(data) == set(fields) and {"V", "p", "H"} <= set(data)
    mesh = sim.surface.mesh
    mips = mesh.MapToAllElements(ngs.IntegrationRule(points=_NG_REF, weights=[0] * 6), ngs.BND)
    X = np.asarray(sim.surface.position(mips)).reshape(-1, 6, 3)
    np.testing.assert_allclose(pts[cells], X, atol=1e-12)
    for name, cf in fields.items():
        ref = np.asarray(cf(mips)).reshape(len(cells), 6, -1)
        got = data[name].reshape(len(pts), -1)[cells]
        assert np.isfinite(got).all() and got.shape == ref.shape
        np.testing.assert_allclose(got, ref, atol=1e-10 * max(1.0, np.abs(ref).max()), err_msg=name)
    assert np.ptp(data["H"]) > 0.1 and np.abs(data["V"]).max() > 0             # non-trivial fields


def test_subdivision_0_writes_linear_triangles_on_the_vertices(run, tmp_path):
    sim, _ = run
    mesh = sim.surface.mesh
    series = VTKSeries(mesh, sim.state.output_fields(), tmp_path, subdivision=0)
    series.write(0.5, 7)
    grid, pts, cells, types, data = read_vtu(tmp_path / "fields_0000007.vtu")
    assert (types == VTK_TRIANGLE).all() and cells.shape == (mesh.GetNE(ngs.BND), 3) and len(pts) == mesh.nv
    V, edges, mult = corner_topology(cells)
    assert (mult == 2).all() and V - len(edges) + len(cells) == 2
    assert set(data) == set(sim.state.output_fields()) and all(np.isfinite(v).all() for v in data.values())
    with pytest.raises(lipidflow.ConfigError, match="vtk_subdivision"):
        lipidflow.load_config(DEMO, overrides={"output.vtk_subdivision": 2})


def test_a_node_numbering_that_does_not_match_the_reference_points_is_caught(run):
    sim, _ = run
    mesh = sim.surface.mesh
    cells, n = surface_nodes(mesh, 1)
    evaluate_at_nodes(mesh, {}, cells, n, 1)
    with pytest.raises(RuntimeError, match="copies of a shared node"):
        evaluate_at_nodes(mesh, {}, cells[:, [0, 1, 2, 4, 5, 3]], n, 1)   # mid-edge nodes rotated


def test_the_pvd_lists_the_frames(run):
    _, res = run
    folder = res.path / "paraview"
    ds = list(ET.parse(folder / "fields.pvd").getroot().iter("DataSet"))
    assert [d.get("file") for d in ds] == [f"fields_{s:07d}.vtu" for s in (0, 2, 4)]
    assert [p.name for p in sorted(folder.glob("fields_*.vtu"))] == [d.get("file") for d in ds]
    assert [float(d.get("timestep")) for d in ds] == pytest.approx([0.0, 0.02, 0.04])
    assert not list(folder.glob(".*tmp*"))                        # no temporary file left behind
