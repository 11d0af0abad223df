"""Tests for lipidflow.geometry.meshfile: reading, validating and orienting closed surface files."""
from __future__ import annotations

import time

import meshio
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from lipidflow.geometry.meshfile import (
    SurfaceFileError,
    mesh_from_file,
    orient_triangulation,
    read_triangulation,
    validate_triangulation,
)

RADIUS = 1.5
N_SPHERE = 300


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------
def sphere(n=N_SPHERE, r=RADIUS, centre=(0.0, 0.0, 0.0)):
    """Outward-oriented triangulated sphere: convex hull of Fibonacci points."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    pts = r * np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])
    hull = ConvexHull(pts)
    tri = hull.simplices.copy()
    p0, p1, p2 = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), hull.equations[:, :3]) < 0
    tri[inward] = tri[inward][:, ::-1]  # ConvexHull simplices are not consistently oriented
    return pts + np.asarray(centre), tri


def torus(nu=40, nv=16, R=2.0, r=0.7):
    """Structured genus-1 torus triangulation (outward oriented)."""
    u = np.arange(nu) * 2 * np.pi / nu
    v = np.arange(nv) * 2 * np.pi / nv
    U, V = np.meshgrid(u, v, indexing="ij")
    pts = np.column_stack([((R + r * np.cos(V)) * np.cos(U)).ravel(),
                           ((R + r * np.cos(V)) * np.sin(U)).ravel(),
                           (r * np.sin(V)).ravel()])
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = i * nv + j, ((i + 1) % nu) * nv + j
    c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    tri = np.concatenate([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                          np.column_stack([a.ravel(), c.ravel(), d.ravel()])])
    return pts, tri


def tetra(offset=(0.0, 0.0, 0.0), scale=1.0):
    pts = scale * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) + np.asarray(offset)
    tri = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    return pts, tri


def write(path, points, cells):
    """Write with meshio; ``cells`` is an (m, 3) triangle array or a list of (type, data)."""
    if isinstance(cells, np.ndarray):
        cells = [("triangle", cells)]
    meshio.write(str(path), meshio.Mesh(np.asarray(points, dtype=float), cells))
    return path


def signed_volume(points, tri):
    p0, p1, p2 = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    return float(np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum()) / 6.0


def assert_consistent(tri):
    """Every directed edge appears exactly once (neighbours traverse shared edges oppositely)."""
    key = tri.ravel().astype(np.int64) * (int(tri.max()) + 1) + np.roll(tri, -1, axis=1).ravel()
    assert len(np.unique(key)) == len(key)


def ngsolve_area_volume(mesh):
    import ngsolve as ngs

    n = ngs.specialcf.normal(3)
    area = ngs.Integrate(1, mesh, ngs.BND)
    volume = ngs.Integrate(ngs.x * n[0] + ngs.y * n[1] + ngs.z * n[2], mesh, ngs.BND) / 3
    return area, volume


SPHERE_VOLUME = signed_volume(*sphere())


# ------------------------------------------------------------------------------------------
# valid input
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "vtu", "msh", "off"])
def test_read_formats(tmp_path, ext):
    pts, tri = sphere()
    path = write(tmp_path / f"sphere.{ext}", pts, tri)
    points, triangles = read_triangulation(path)
    assert points.shape == (N_SPHERE, 3) and points.dtype == np.float64
    assert triangles.shape == tri.shape and np.issubdtype(triangles.dtype, np.integer)
    assert_consistent(triangles)
    assert signed_volume(points, triangles) == pytest.approx(SPHERE_VOLUME, rel=1e-5)

    mesh = mesh_from_file(str(path))
    area, volume = ngsolve_area_volume(mesh)
    assert area == pytest.approx(4 * np.pi * RADIUS**2, rel=0.03)
    assert volume == pytest.approx(SPHERE_VOLUME, rel=1e-5)  # > 0: NGSolve normal is outward
    assert mesh.GetBoundaries() == ("surface",)
    assert mesh.nv == N_SPHERE and mesh.ne == 0


def test_inward_file_is_flipped(tmp_path):
    pts, tri = sphere()
    path = write(tmp_path / "inward.stl", pts, tri[:, ::-1])
    points, triangles = read_triangulation(path)
    assert signed_volume(points, triangles) > 0
    assert ngsolve_area_volume(mesh_from_file(path))[1] == pytest.approx(SPHERE_VOLUME, rel=1e-5)


@pytest.mark.parametrize("n_flipped", [1, "half"])
def test_inconsistent_orientation_is_repaired(tmp_path, n_flipped):
    pts, tri = sphere()
    tri = tri.copy()
    rng = np.random.default_rng(3)
    flip = np.zeros(len(tri), bool)
    if n_flipped == 1:
        flip[7] = True
    else:
        flip[rng.random(len(tri)) < 0.5] = True
    tri[flip] = tri[flip][:, ::-1]
    path = write(tmp_path / "mixed.obj", pts, tri)
    points, triangles = read_triangulation(path)
    assert_consistent(triangles)
    assert signed_volume(points, triangles) == pytest.approx(SPHERE_VOLUME, rel=1e-5)
    # same triangles (as vertex sets) as in the file, point order preserved
    np.testing.assert_array_equal(points, pts)
    np.testing.assert_array_equal(np.sort(triangles, axis=1), np.sort(tri, axis=1))


def test_unmerged_and_near_coincident_points_are_merged(tmp_path):
    pts, tri = sphere()
    soup = pts[tri].reshape(-1, 3)  # every triangle with its own three points (like STL)
    soup = soup + np.random.default_rng(0).normal(scale=1e-13, size=soup.shape)
    extra = np.array([[10.0, 10.0, 10.0]])  # unused point
    path = write(tmp_path / "soup.vtu", np.vstack([soup, extra]),
                 [("triangle", np.arange(len(soup)).reshape(-1, 3)),
                  ("vertex", np.array([[len(soup)]])), ("line", np.array([[0, 1]]))])
    points, triangles = read_triangulation(path)
    assert points.shape == (N_SPHERE, 3)
    assert_consistent(triangles)
    assert signed_volume(points, triangles) == pytest.approx(SPHERE_VOLUME, rel=1e-6)


def test_torus_genus_one_is_accepted(tmp_path):
    pts, tri = torus()
    path = write(tmp_path / "torus.ply", pts, tri[:, ::-1])
    points, triangles = read_triangulation(path)
    assert signed_volume(points, triangles) > 0
    area, volume = ngsolve_area_volume(mesh_from_file(path))
    assert area == pytest.approx(4 * np.pi**2 * 2.0 * 0.7, rel=0.03)
    assert volume == pytest.approx(2 * np.pi**2 * 2.0 * 0.7**2, rel=0.05)


def test_surface_fem_on_file_mesh(tmp_path):
    import ngsolve as ngs

    pts, tri = sphere()
    mesh = mesh_from_file(write(tmp_path / "s.stl", pts, tri))
    fes = ngs.H1(mesh, order=2, definedon=mesh.Boundaries("surface"))
    u, v = fes.TnT()
    a = ngs.BilinearForm(fes)
    a += (ngs.grad(u).Trace() * ngs.grad(v).Trace() + u * v) * ngs.ds
    f = ngs.LinearForm(fes)
    f += v * ngs.ds
    a.Assemble()
    f.Assemble()
    gf = ngs.GridFunction(fes)
    gf.vec.data = a.mat.Inverse(fes.FreeDofs()) * f.vec
    # -Δ_Γ u + u = 1 on a closed surface has the solution u = 1
    assert ngs.Integrate((gf - 1) ** 2, mesh, ngs.BND) < 1e-16


def test_orient_and_validate_arrays():
    pts, tri = sphere()
    validate_triangulation(pts, tri[:, ::-1])  # orientation of the input does not matter
    oriented = orient_triangulation(pts, tri[:, ::-1])
    assert signed_volume(pts, oriented) > 0
    assert_consistent(oriented)
    with pytest.raises(SurfaceFileError, match=r"^cell membrane: not closed"):
        validate_triangulation(pts, tri[1:], name="cell membrane")
    with pytest.raises(SurfaceFileError, match=r"^surface: .*integers"):
        validate_triangulation(pts, tri.astype(float))
    with pytest.raises(SurfaceFileError, match=r"^surface: triangle refers to point"):
        validate_triangulation(pts[:-1], tri)
    with pytest.raises(SurfaceFileError, match=r"^surface: .*degenerate"):
        validate_triangulation(pts, np.vstack([tri, [[0, 0, 1]]]))


def test_validation_is_fast_for_200k_triangles():
    pts, tri = torus(nu=500, nv=200)
    assert len(tri) == 200_000
    tri = tri.copy()
    flip = np.random.default_rng(1).random(len(tri)) < 0.5
    tri[flip] = tri[flip][:, ::-1]
    t0 = time.perf_counter()
    oriented = orient_triangulation(pts, tri)
    assert time.perf_counter() - t0 < 5.0  # about 0.5 s on a laptop
    assert_consistent(oriented)
    assert signed_volume(pts, oriented) > 0


# ------------------------------------------------------------------------------------------
# invalid input: each raises SurfaceFileError with a one-line message naming the file
# ------------------------------------------------------------------------------------------
# minimal 6-vertex triangulation of the real projective plane (each of the 15 edges of K6
# lies in exactly two of the 10 triangles; Euler characteristic 6 - 15 + 10 = 1)
RP2_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 5, 1],
                          [1, 2, 4], [2, 3, 5], [3, 4, 1], [4, 5, 2], [5, 1, 3]])


def _missing(tmp_path):
    return tmp_path / "missing.stl"


def _garbage(tmp_path):
    path = tmp_path / "garbage.stl"
    path.write_bytes(np.random.default_rng(0).bytes(2000))
    return path


def _garbage_xml(tmp_path):  # meshio calls sys.exit() after its readers fail on this one
    path = tmp_path / "garbage.vtu"
    path.write_text("<xml garbage")
    return path


def _unknown_format(tmp_path):
    path = tmp_path / "sphere.xyz123"
    path.write_text("hello\n")
    return path


def _empty(tmp_path):
    path = tmp_path / "empty.stl"
    path.write_bytes(b"")
    return path


def _open(tmp_path):
    pts, tri = sphere()
    return write(tmp_path / "open.stl", pts, tri[1:])


def _fin(tmp_path):
    pts, tri = sphere()
    a, b, c = tri[0]
    tip = 2.0 * (pts[a] + pts[b] + pts[c]) / 3  # outside the sphere
    return write(tmp_path / "fin.obj", np.vstack([pts, tip]), np.vstack([tri, [[a, b, len(pts)]]]))


def _duplicate_triangle(tmp_path):
    pts, tri = sphere()
    return write(tmp_path / "dup.vtu", pts, np.vstack([tri, tri[:1]]))


def _tets_sharing_edge(tmp_path):
    pa, ta = tetra()
    # second tetrahedron on vertices 0, 1 of the first and two new points below it
    pb = np.array([[0.5, -1.0, -0.2], [0.3, -0.5, -1.0]])
    tb = np.array([[0, 1, 4], [0, 4, 5], [0, 5, 1], [1, 5, 4]])
    return write(tmp_path / "edge_tets.ply", np.vstack([pa, pb]), np.vstack([ta, tb]))


def _tets_sharing_vertex(tmp_path):
    pa, ta = tetra()
    pb, tb = tetra(scale=-1.0)  # mirrored through the common vertex 0
    tb = np.where(tb == 0, 0, tb + 3)
    return write(tmp_path / "bowtie.vtu", np.vstack([pa, pb[1:]]), np.vstack([ta, tb]))


def _projective_plane(tmp_path):
    pts = np.random.default_rng(5).normal(size=(6, 3))  # self-intersecting embedding
    return write(tmp_path / "rp2.obj", pts, RP2_TRIANGLES)


def _quads(tmp_path):
    pts = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    quads = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
    return write(tmp_path / "cube.obj", pts, [("quad", quads)])


def _two_spheres(tmp_path):
    pa, ta = sphere(n=60)
    pb, tb = sphere(n=60, centre=(5.0, 0.0, 0.0))
    return write(tmp_path / "two.stl", np.vstack([pa, pb]), np.vstack([ta, tb + len(pa)]))


def _collapsed(tmp_path):
    pts, tri = sphere()
    pts = pts.copy()
    pts[tri[0, 1]] = pts[tri[0, 0]]  # two corners of a triangle coincide after merging
    with np.errstate(invalid="ignore"):  # meshio's STL writer normalises zero normals
        return write(tmp_path / "collapsed.stl", pts, tri)


@pytest.mark.parametrize(
    "make, keyword",
    [
        (_missing, "does not exist"),
        (_garbage, "unreadable"),
        (_garbage_xml, "unreadable"),
        (_unknown_format, "unreadable"),
        (_empty, "no triangles"),
        (_open, "not closed"),
        (_fin, "not manifold"),
        (_duplicate_triangle, "not manifold"),
        (_tets_sharing_edge, "not manifold"),
        (_tets_sharing_vertex, "not manifold"),
        (_projective_plane, "not orientable"),
        (_quads, "only triangles"),
        (_two_spheres, "connected component"),
        (_collapsed, "degenerate"),
    ],
    ids=lambda x: getattr(x, "__name__", x).strip("_"),
)
def test_bad_files(tmp_path, make, keyword):
    path = make(tmp_path)
    for reader in (read_triangulation, mesh_from_file):
        with pytest.raises(SurfaceFileError) as info:
            reader(path)
        msg = str(info.value)
        assert msg.startswith(f"mesh file '{path}': ")
        assert keyword in msg
        assert "\n" not in msg
    assert isinstance(info.value, ValueError)


def test_error_details(tmp_path):
    with pytest.raises(SurfaceFileError, match=r"not closed: 3 boundary edges \(each edge must be shared"):
        read_triangulation(_open(tmp_path))
    with pytest.raises(SurfaceFileError, match=r"not manifold: 1 vertex where separate sheets touch"):
        read_triangulation(_tets_sharing_vertex(tmp_path))
    with pytest.raises(SurfaceFileError, match=r"not manifold: 1 edge shared by more than 2 triangles"):
        read_triangulation(_tets_sharing_edge(tmp_path))
    with pytest.raises(SurfaceFileError, match=r"2 connected components"):
        read_triangulation(_two_spheres(tmp_path))
    with pytest.raises(SurfaceFileError, match=r"only triangles allowed, found 6 quad cells"):
        read_triangulation(_quads(tmp_path))
