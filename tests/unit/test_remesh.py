"""Remeshing pieces (issue 22; docs/remeshing.md): the P2 nodal interpolant, closest points on curved elements, the
new mesh of a curved surface, the area/volume restore, the transfer of a smooth field, the monitor, the config."""
import numpy as np
import ngsolve as ngs
import pytest

import lipidflow
from lipidflow.config import ConfigError
from lipidflow.discretization.spaces import BND, scalar_p2, vector_p2
from lipidflow.geometry import surfaces
from lipidflow.geometry import remesh as R
from lipidflow.geometry.meshfile import ngsolve_surface_mesh
from lipidflow.loop.remeshing import monitor
from lipidflow.timestepping.motion import AreaMotion
from lipidflow.timestepping.transfer import restore_area_volume

PAPER = [surfaces.Perturbation(5, 3, 0.5)]


def _tetrahedron():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    tris = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return ngsolve_surface_mesh(pts, tris)


def test_edge_bubble_is_minus_one_eighth_at_the_midpoint():
    """set_p2_nodal relies on NGSolve's order-2 edge DOF being the coefficient of a bubble that is −1/8 at the
    midpoint, with vertex DOFs first (nv of them) and then one per edge."""
    mesh = _tetrahedron()
    fes = ngs.H1(mesh, order=2)
    assert fes.ndof == mesh.nv + len(mesh.edges)
    gf = ngs.GridFunction(fes)
    gf.vec.FV().NumPy()[mesh.nv:] = 1.0
    ir = ngs.IntegrationRule([(0.5, 0.0), (0.5, 0.5), (0.0, 0.5)], [0.0] * 3)
    vals = np.asarray(gf(mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND)))
    assert np.allclose(vals, R._EDGE_BUBBLE_AT_MIDPOINT)


def test_p2_nodal_interpolant_is_exact_for_quadratics():
    mesh = _tetrahedron()
    f = lambda p: p[:, 0] ** 2 - 3 * p[:, 1] * p[:, 2] + p[:, 0]   # noqa: E731
    pts = np.array([[v.point[i] for i in range(3)] for v in mesh.vertices])
    ev = np.array([[v.nr for v in e.vertices] for e in mesh.edges])
    mid = 0.5 * (pts[ev[:, 0]] + pts[ev[:, 1]])
    for space in (ngs.H1(mesh, order=2), ngs.VectorH1(mesh, order=2)):
        gf = ngs.GridFunction(space)
        dim = gf.dim
        R.set_p2_nodal(gf, np.repeat(f(pts)[:, None], dim, 1), np.repeat(f(mid)[:, None], dim, 1))
        exact = ngs.x ** 2 - 3 * ngs.y * ngs.z + ngs.x
        err = ngs.Integrate(ngs.InnerProduct(gf - (exact if dim == 1 else ngs.CF((exact,) * 3)),
                                             gf - (exact if dim == 1 else ngs.CF((exact,) * 3))), mesh, ngs.BND)
        assert err < 1e-24


def test_closest_points_on_the_curved_elements():
    """Points moved off the curved P2 surface by 0.01 along its normal: the closest point found is never farther than
    0.01, and it is the point they came from (to 1e-8) for all but those near an edge, where ν jumps (C⁰ surface)."""
    s = surfaces.sphere(1.0, 0.3, PAPER)
    P = R.P2Patches(s)
    rng = np.random.default_rng(1)
    el = rng.integers(0, P.n_elements, 200)
    ref = rng.dirichlet([1, 1, 1], 200)[:, 1:]
    x = P.position(el, ref)
    nu = P.evaluate(s.normal, el, ref)
    e, r, y, d = P.project(x + 0.01 * nu)
    assert np.all(d <= 0.01 + 1e-12)
    back = np.linalg.norm(y - x, axis=1) < 1e-8
    assert back.mean() > 0.95 and np.allclose(d[back], 0.01, atol=1e-8)


def test_new_mesh_of_the_paper_surface():
    """maxh 0.2: angles ≥ 25°, area and volume within 2e-3 / 1e-3 before the restore, and U_H of the new mesh's own
    curvature within 1 % of the old one's (the normal-consistent edge midpoints; closest-point midpoints gave +1.2 %: validation/remesh_midpoints.py)."""
    s = surfaces.sphere(1.0, 0.2, PAPER)
    P = R.P2Patches(s)
    res = R.remesh(P, 0.2, 0.05, np.inf)
    n = R.surface_from(res)
    assert monitor(n, 0.05)["min_angle_deg"] >= 25
    assert abs(n.area() / s.area() - 1) < 2e-3 and abs(n.volume() / s.volume() - 1) < 1e-3
    m = AreaMotion()

    def U(srf):
        H = m.initial_curvature(srf, vector_p2(srf.mesh), scalar_p2(srf.mesh), "umfpack")
        return float(srf.integrate(0.1 * H * H))

    assert abs(U(n) / U(s) - 1) < 0.01


def test_curvature_sizes_refine_where_curved():
    """h = c/|k|_max: on an ellipsoid (a, a, 0.4a), the rim (|k| = 6.25/a) gets smaller elements than the poles."""
    s = surfaces.ellipsoid((1.0, 1.0, 0.4), 0.3)
    res = R.remesh(R.P2Patches(s), 0.3, 0.05, 0.5)
    n = R.surface_from(res)
    V = n.vertex_positions()
    h = np.linalg.norm(V[:, 1] - V[:, 0], axis=1)
    c = V.mean(axis=1)
    rim, pole = np.abs(c[:, 2]) < 0.1, np.abs(c[:, 2]) > 0.35
    assert h[rim].mean() < 0.6 * h[pole].mean()


def test_restore_area_and_volume():
    """An ellipsoid: both to 1e-12. A sphere: dA = (2/R) dV, the two cannot be set independently: only the one
    asked for is restored."""
    s = surfaces.ellipsoid((1.2, 1.0, 0.8), 0.3)
    A, V = s.area(), s.volume()
    shift = s.displacement.vec.CreateVector()
    g = ngs.GridFunction(s.displacement.space)
    g.Set(0.01 * ngs.CF((ngs.x, 0, 0)), definedon=s.mesh.Boundaries(BND))
    shift.data = g.vec
    s.move(shift)
    ea, ev, which = restore_area_volume(s, A, V)
    assert which == "both" and abs(ea) < 1e-12 and abs(ev) < 1e-12
    sph = surfaces.sphere(1.0, 0.3)
    ea, ev, which = restore_area_volume(sph, sph.area() * (1 + 1e-3), sph.volume(), keep="volume")
    assert which == "volume" and abs(ev) < 1e-12


def test_transfer_of_a_smooth_field_converges():
    """The nodal interpolant at the projected points of the old P2 field: L² error of f = xy + z² shrinks like h³
    (fitted rate ≥ 2.5 from maxh 0.4 to 0.2)."""
    errs, hs = [], (0.4, 0.28, 0.2)
    f = ngs.x * ngs.y + ngs.z ** 2
    for h in hs:
        s = surfaces.sphere(1.0, h)
        old = ngs.GridFunction(scalar_p2(s.mesh))
        old.Set(f, definedon=s.mesh.Boundaries(BND))
        P = R.P2Patches(s)
        res = R.remesh(P, h, h / 4, np.inf)
        n = R.surface_from(res)
        new = ngs.GridFunction(scalar_p2(n.mesh))
        R.set_p2_nodal(new, P.evaluate(old, *res.vertex_source), P.evaluate(old, *res.midpoint_source))
        errs.append(np.sqrt(float(n.integrate((new - f) ** 2))))
    rate = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert rate >= 2.5, (errs, rate)


@pytest.mark.parametrize("table,needle", [
    ({"minh": 0.2, "maxh": 0.1}, "minh"),
    ({"curvature_resolution": 0.5, "max_curvature_resolution": 0.4}, "max_curvature_resolution"),
    ({"max_size_ratio": 3.0}, "max_size_ratio"),
    ({"min_angle_deg": 45}, "min_angle_deg"),
    ({"every": -1}, "every"),
    ({"history": "keep"}, "history"),
    ({"sizes": 1}, "sizes")])
def test_bad_remesh_table_is_a_one_line_error(table, needle):
    with pytest.raises(ConfigError) as exc:
        lipidflow.parse_config({"remesh": {"enabled": True, **table}})
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg.strip(), msg
