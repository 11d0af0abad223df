"""The enclosed-volume constraint (docs/numerics.md §17): conservation, the energy law at constant volume, the
sphere at v = 1, the Laplace law of a sphere with spontaneous curvature, deflation to a target, restart."""
import math

import numpy as np
import pytest

from lipidflow.timestepping.schemes import scheme_names

from lipidflow.diagnostics.energies import evaluate, max_norm
from lipidflow.geometry.surfaces import Perturbation, ellipsoid, reduced_volume, sphere, spheroid_axes
from lipidflow.models.nsh import NSHParams, SurfaceNavierStokesHelfrich
from lipidflow.timestepping.constraints import VolumeConstraint
from tests.conftest import STEPPERS

KAPPA = 0.2


def _stepper(surface, dt, scheme="euler", volume=None, solver="reuse", **params):
    st = STEPPERS[scheme](SurfaceNavierStokesHelfrich(NSHParams(kappa=KAPPA, **params)), surface, dt, volume=volume,
                          solver=solver)
    st.initialize()
    return st


def _energy(st):
    return evaluate(st.model, st.surface, st.state)["E_total"]


@pytest.mark.parametrize("scheme", scheme_names())
def test_volume_conserved_energy_decreases_area_kept(scheme):
    """A prolate spheroid (v = 0.8) relaxing at constant volume: V to 1e-9 relative every step (the free run drifts
    by > 1e-4 in the same steps, so the assertion has teeth), the energy never increases (Stokes: E = U_H),
    the reduced volume stays 0.8, the area stays within 1e-5."""
    axes = spheroid_axes(0.8, "prolate")
    runs = {}
    for label, vol in (("conserve", VolumeConstraint()), ("free", None)):
        s = ellipsoid(axes, 0.5)
        st = _stepper(s, 0.02, scheme, vol, rho=0.0)
        V0, A0, E = s.volume(), s.area(), [_energy(st)]
        drift = []
        for _ in range(8):
            st.step()
            drift.append(abs(s.volume() / V0 - 1))
            E.append(_energy(st))
        runs[label] = (max(drift), np.diff(E), abs(s.area() / A0 - 1), st, s)
    drift, dE, dA, st, s = runs["conserve"]
    assert drift < 1e-9, drift
    assert runs["free"][0] > 1e-4, runs["free"][0]
    assert np.all(dE <= 1e-12 * abs(_energy(st))), dE
    assert dA < 1e-5
    assert abs(reduced_volume(s.area(), s.volume()) - 0.8) < 1e-5
    assert st.state.pressure_jump < 0   # a prolate below v = 1 is sucked in (reference p = ΔpR³/κ ≈ −12.8)


def test_energy_law_includes_the_pressure_work_during_deflation():
    """Deflation of a perturbed sphere from v₀ ≈ 0.97 towards v = 0.9 over T = 0.2: the volume follows the moving
    target to 1e-6 (the issue asks 1e-3); the constraint does work Δp(V^{n+1} − V^n)/τ ≠ 0, and the Euler energy law
    (E^{n+1} − E^n)/τ + D − Δp(V^{n+1} − V^n)/τ ≤ small holds only with it."""
    s = sphere(1.0, 0.35, [Perturbation(2, 0, 0.35)])
    vol = VolumeConstraint(reduced_volume=0.9, deflation_time=0.2)
    st = _stepper(s, 0.02, "euler", vol, rho=0.0)
    v0 = reduced_volume(s.area(), s.volume())
    assert 0.95 < v0 < 0.99
    t, E_prev = 0.0, _energy(st)
    powers, resid_with, resid_without = [], [], []
    for _ in range(10):
        st.step()
        t += 0.02
        target = vol.target(t)
        assert abs(s.volume() / target - 1) < 1e-6   # one projection pass: O(δ²), 3e-8 measured
        E = _energy(st)
        P, D = st.state.pressure_power, st.state.dissipation
        powers.append(P)
        resid_with.append((E - E_prev) / 0.02 + D - P)
        resid_without.append((E - E_prev) / 0.02 + D)
        E_prev = E
    # v = V/((4π/3)R_A³) also moves with the area (target volume is at A₀): within the area drift
    assert reduced_volume(s.area(), s.volume()) == pytest.approx(0.9, abs=1e-3)
    work = sum(powers) * 0.02
    assert abs(work) > 1e-3   # the constraint does work while the target moves
    # without the pressure work, the energy law is violated by far more than with it
    assert max(abs(r) for r in resid_with) < 0.2 * max(abs(r) for r in resid_without)


@pytest.mark.parametrize("scheme", scheme_names())
def test_sphere_at_v1_stays_a_sphere_at_rest(scheme):
    """v = 1 is degenerate (a constant surface pressure and Δp exert the same normal force): the regularised
    constraint (§17.2) must keep the sphere at rest like the free model, with the same volume and shape."""
    def spread():   # of the corner radii (0.039 on the initial mesh: netgen's corners are not all at r = 1)
        P = s.vertex_positions().reshape(-1, 3)
        r = np.linalg.norm(P - P.mean(axis=0), axis=1)
        return r.max() - r.min()

    speeds = {}
    for label, vol in (("conserve", VolumeConstraint()), ("free", None)):
        s = sphere(1.0, 0.3)
        spread0 = spread()
        st = _stepper(s, 1e-2, scheme, vol, rho=1.0, H0=0.5)
        V0 = s.volume()
        for _ in range(8 if scheme == "euler" else 10):
            st.step()
        speeds[label] = max_norm(s, st.state.V)
        assert abs(spread() - spread0) < 1e-4
        if vol is not None:
            assert abs(s.volume() / V0 - 1) < 1e-9
    assert speeds["conserve"] < 1.5 * speeds["free"] + 1e-5, speeds
    assert speeds["conserve"] < 2e-3


def _laplace_residual(maxh):
    """Sphere R = 1 with H0 = 0.5 at rest: normal force balance Δp − 2p̄/R = −2κ(2/R + H0)/R² (p̄ the mean of p̃;
    docs/numerics.md §17.4). Returns the relative error of the left side."""
    R, H0 = 1.0, 0.5
    s = sphere(R, maxh)
    st = _stepper(s, 1e-2, "euler", VolumeConstraint(), rho=0.0, H0=H0)
    for _ in range(4):
        st.step()
    p_mean = s.integrate(st.state.p) / s.area()
    lhs = st.state.pressure_jump - 2 * p_mean / R
    exact = -2 * KAPPA * (2 / R + H0) / R**2
    return abs(lhs / exact - 1)


def test_laplace_law_of_a_sphere_with_spontaneous_curvature_converges():
    """The known multiplier: at v = 1 only the combination Δp − 2p̄/R is determined, by the bending force; its
    error is O(h²) (measured 1.1e-2 at maxh 0.3, 2.8e-3 at 0.15)."""
    e1, e2 = _laplace_residual(0.3), _laplace_residual(0.15)
    rate = math.log(e1 / e2) / math.log(2)
    assert e1 < 0.02 and e2 < 0.005, (e1, e2)
    assert rate > 1.5, (e1, e2, rate)


def test_constraint_restart_is_bitwise():
    """state_arrays/load_state carry the clock, the target and Δp: a resumed deflation equals the uninterrupted."""
    def make():
        s = sphere(1.0, 0.4, [Perturbation(2, 0, 0.3)])
        # the fresh solver: the reuse solver's state travels in the checkpoint's solver arrays, not in state_arrays
        return _stepper(s, 0.02, "euler", VolumeConstraint(reduced_volume=0.9, deflation_time=0.1), solver="fresh",
                        rho=0.0)

    a = make()
    for _ in range(3):
        a.step()
    snap = {k: np.array(v) for k, v in a.state_arrays().items()}
    for _ in range(3):
        a.step()
    b = make()
    b.load_state(snap)
    for _ in range(3):
        b.step()
    assert b.t == pytest.approx(a.t, abs=0) and b.state.pressure_jump == a.state.pressure_jump
    assert np.array_equal(a.surface.displacement.vec.FV().NumPy(), b.surface.displacement.vec.FV().NumPy())


@pytest.mark.parametrize("name", ["be", "lh"])
def test_order_models_keep_the_volume_and_the_energy_law(name):
    """The constraint lives in the shared fluid system: BE and LH (paper parameters, a Lo patch in β⁰) on a
    perturbed sphere keep V to 1e-9 and a non-increasing total energy (Euler)."""
    from lipidflow.build import build_simulation
    from lipidflow.config import parse_config

    cfg = parse_config({
        "model": {"name": name}, "constraints": {"volume": "conserve"},
        "surface": {"maxh": 0.45, "perturbation": [{"l": 2, "m": 0, "amplitude": 0.3}]},
        "initial": {"beta": {"mean": 0.5, "patch": {"direction": [0.0, 0.0, 1.0], "radius_deg": 40.0,
                                                     "value": 0.66, "width_deg": 10.0}}},
        "time": {"scheme": "euler", "adaptive": False, "dt": 0.01, "t_end": 0.06}, "mesh": {"motion": "bgn"},
        "output": {"vtk_every": 0, "plot": False}})
    sim = build_simulation(cfg)
    V0 = sim.diagnostics["volume"]
    E = [sim.diagnostics["E_total"]]
    while not sim.done:
        sim.step()
        assert abs(sim.diagnostics["volume"] / V0 - 1) < 1e-9
        E.append(sim.diagnostics["E_total"])
    assert np.all(np.diff(E) <= 1e-10 * abs(E[0])), np.diff(E)
    assert sim.diagnostics["pressure_jump"] != 0.0
