"""Self-contact and self-intersection detection (issue 22; lipidflow.geometry.contact): facing sheets, sheets
passed through each other, no contact of a surface with itself, the normal and neighbour filters, the NGSolve
surfaces."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lipidflow.geometry.contact import SAMPLE_POINTS, element_neighbours, sheet_distance

H = 0.05


def _grid(n=20, spacing=H):
    """n × n vertices (xy plane, z = 0), each square split into two triangles: vertices (n², 3), triangles."""
    u = np.arange(n) * spacing
    X, Y = np.meshgrid(u, u, indexing="ij")
    verts = np.stack([X.ravel(), Y.ravel(), np.zeros(n * n)], axis=1)
    k = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()   # lower-left corner of each square
    tris = np.concatenate([np.stack([k, k + n, k + n + 1], 1), np.stack([k, k + n + 1, k + 1], 1)])
    return verts, tris


def _samples(verts, tris):
    """Corners, edge midpoints and centroid of every (flat) triangle, as lipidflow samples a curved one."""
    ref = np.asarray(SAMPLE_POINTS)
    lam = np.stack([1 - ref[:, 0] - ref[:, 1], ref[:, 0], ref[:, 1]], axis=1)   # (7, 3) barycentric
    pts = np.einsum("sk,mkd->msd", lam, verts[tris]).reshape(-1, 3)
    return pts, np.repeat(np.arange(len(tris)), len(ref))


def _two_sheets(z_b, normal_a, normal_b, n=20, glue=False):
    """Sheet A at z = 0 and sheet B at z = z_b (same xy grid, so samples lie exactly above each other), with
    constant normals; separate components of the triangle table unless ``glue`` (B reuses A's vertices)."""
    verts, tris = _grid(n)
    pa, ea = _samples(verts, tris)
    pb = pa + [0.0, 0.0, z_b]
    tris_b = tris if glue else tris + len(verts)
    points = np.concatenate([pa, pb])
    normals = np.concatenate([np.tile(normal_a, (len(pa), 1)), np.tile(normal_b, (len(pb), 1))]).astype(float)
    element = np.concatenate([ea, ea + len(tris)])
    return points, normals, element, np.concatenate([tris, tris_b])


def _icosphere(levels=2):
    """Unit icosphere: an icosahedron, each triangle split into four ``levels`` times, projected to the sphere."""
    t = (1 + math.sqrt(5)) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
         (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
         (8, 6, 7), (9, 8, 1)]
    verts, tris = np.array(v, dtype=float), np.array(f)
    for _ in range(levels):
        edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        mid = len(verts) + inv.reshape(3, -1)                        # midpoint vertex of edges 01, 12, 20
        verts = np.concatenate([verts, 0.5 * (verts[uniq[:, 0]] + verts[uniq[:, 1]])])
        a, b, c = tris.T
        ab, bc, ca = mid
        tris = np.concatenate([np.stack(s, 1) for s in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return verts / np.linalg.norm(verts, axis=1, keepdims=True), tris


def test_facing_sheets_touch_at_their_separation():
    """Two flat sheets 0.2 h apart, normals pointing at each other (the two dimples of a discocyte meeting from
    outside the membrane): contact, and the closest distance is the separation exactly (samples aligned), located
    midway between the sheets."""
    rep = sheet_distance(*_two_sheets(0.2 * H, (0, 0, 1), (0, 0, -1)), H)
    assert rep.touching()
    assert rep.min_distance == pytest.approx(0.2 * H, abs=1e-9)
    assert rep.location[2] == pytest.approx(0.1 * H, abs=1e-12)
    # every sample has its partner straight above it (more pairs: a laterally offset one is still < 0.5 h)
    assert rep.pairs >= 20 * 20 * 2 - 1


def test_sheets_far_apart_do_not_touch():
    """The same sheets 3 h apart, beyond the search radius 2 h: no contact and no pair within reach (inf)."""
    rep = sheet_distance(*_two_sheets(3 * H, (0, 0, 1), (0, 0, -1)), H)
    assert not rep.touching() and rep.pairs == 0
    assert rep.min_distance == math.inf or rep.min_distance >= 2 * H
    assert rep.location is None or rep.min_distance >= 2 * H


def test_a_sphere_never_touches_itself():
    """A closed icosphere (two subdivisions, 320 triangles, samples on the sphere with the radial normal): the
    surface around a point is its neighbourhood (excluded) or has parallel normals; opposing normals are a chord
    √3 away, far beyond the search radius. So no contact, not even with only the element itself excluded."""
    verts, tris = _icosphere(2)
    pts, element = _samples(verts, tris)
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    h = float(np.linalg.norm(verts[tris[:, 0]] - verts[tris[:, 1]], axis=1).mean())
    for rings in (2, 0):
        rep = sheet_distance(pts, pts.copy(), element, tris, h, rings=rings)
        assert not rep.touching() and rep.min_distance == math.inf and rep.location is None


def test_sheets_passed_through_each_other_count_as_contact():
    """Self-intersection: sheet B at z = −0.2 h with normals −z, i.e. the sheets crossed and their normals point
    away from each other (B lies behind A, A behind B). That is contact too, at the same distance."""
    rep = sheet_distance(*_two_sheets(-0.2 * H, (0, 0, 1), (0, 0, -1)), H)
    assert rep.touching()
    assert rep.min_distance == pytest.approx(0.2 * H, abs=1e-9)


def test_parallel_normals_are_not_contact():
    """Two sheets 0.2 h apart with parallel normals (+z both: stacked layers of a fold, not two sheets facing
    across a gap) are not reported: the normals do not oppose."""
    for z_b in (0.2 * H, -0.2 * H):
        rep = sheet_distance(*_two_sheets(z_b, (0, 0, 1), (0, 0, 1)), H)
        assert not rep.touching() and rep.min_distance == math.inf


def test_neighbouring_elements_are_excluded():
    """The facing sheets, but B's triangles reuse A's vertices: each close pair lies in elements sharing vertices
    (neighbours within 2 rings), which is the surface itself, not contact. With ``rings=0`` (only the element
    itself excluded) the same pairs are contact."""
    sheets = _two_sheets(0.2 * H, (0, 0, 1), (0, 0, -1), glue=True)
    assert not sheet_distance(*sheets, H).touching()
    assert sheet_distance(*sheets, H, rings=0).touching()


def test_element_neighbours_grow_by_one_vertex_ring_per_ring():
    """On a triangle strip (triangle k has vertices k, k+1, k+2) elements share a vertex iff they are ≤ 2 apart,
    so ``rings`` r reaches 2r elements; ``rings=0`` is the element alone."""
    k = np.arange(30)
    tris = np.stack([k, k + 1, k + 2], axis=1)
    a, b = np.meshgrid(k, k, indexing="ij")
    for rings in (0, 1, 2, 3):
        near = element_neighbours(tris, rings).toarray()
        assert np.array_equal(near, np.abs(a - b) <= 2 * rings)


def _reference(points, normals, element, tris, h, fraction=0.5, rings=2, search=2.0):
    """The definition, plainly: all pairs within search·h in x, dense neighbour matrix, the same filters."""
    pairs = cKDTree(points).query_pairs(search * h, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    m = len(tris)
    inc = np.zeros((m, tris.max() + 1), dtype=int)
    inc[np.arange(m)[:, None], tris] = 1
    step = (inc @ inc.T > 0).astype(int)
    near = np.eye(m, dtype=int)
    for _ in range(rings):
        near = (near @ step > 0).astype(int)
    d = points[j] - points[i]
    ok = ((np.sum(normals[i] * normals[j], 1) < -0.5) & (np.sum(d * normals[i], 1) * np.sum(d * normals[j], 1) <= 0)
          & (near[element[i], element[j]] == 0))
    dist = np.linalg.norm(d[ok], axis=1)
    return (dist.min() if dist.size else math.inf), int(np.count_nonzero(dist < fraction * h))


def test_the_fast_search_misses_no_pair():
    """sheet_distance finds its candidates in (x, ν) space; on jittered sheets with normals tilted at random up
    to ±70° (many pairs near every filter's edge) it agrees with the plain definition (:func:`_reference`)."""
    rng = np.random.default_rng(7)
    points, normals, element, tris = _two_sheets(0.6 * H, (0, 0, 1), (0, 0, -1), n=12)
    points = points + rng.normal(scale=0.3 * H, size=points.shape)
    normals = normals + rng.uniform(-2.7, 2.7, size=normals.shape) * [1, 1, 0]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    for rings in (0, 1, 2):
        rep = sheet_distance(points, normals, element, tris, H, rings=rings)
        ref_min, ref_pairs = _reference(points, normals, element, tris, H, rings=rings)
        assert ref_pairs > 0 and (rep.min_distance, rep.pairs) == (ref_min, ref_pairs)


def test_lipidflow_surfaces():
    """On NGSolve surfaces (7 samples per curved P2 element): a sphere (h = 0.3) has no contact; the oblate
    ellipsoid (1, 1, 0.05) is two sheets 0.1 sqrt(1 − ρ²) apart at distance ρ from the axis (0.1 on the axis),
    below 0.5 h = 0.15 everywhere: contact. The closest non-neighbouring pair is where the sheets are thinnest
    while still more than 2 rings apart, near the rim (ρ ≈ 0.95, not at the axis): its distance is the local
    thickness, located midway (z ≈ 0)."""
    from lipidflow.geometry import surfaces
    from lipidflow.geometry.contact import surface_contact, surface_samples

    s = surfaces.sphere(1.0, 0.3)
    points, normals, element, tris = surface_samples(s)
    assert points.shape == normals.shape == (7 * len(tris), 3) and element.shape == (7 * len(tris),)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", points, normals) > 0.9)           # outward, on the unit sphere
    assert np.allclose(points[::7], s.vertex_positions()[:, 0])           # the corners, in element order
    assert not surface_contact(s, 0.3).touching()

    rep = surface_contact(surfaces.ellipsoid((1.0, 1.0, 0.05), 0.3), 0.3)
    assert rep.touching()
    rho = math.hypot(rep.location[0], rep.location[1])
    assert rep.min_distance <= 0.1
    assert rep.min_distance == pytest.approx(0.1 * math.sqrt(1 - rho**2), abs=0.01)
    assert abs(rep.location[2]) < 0.01
