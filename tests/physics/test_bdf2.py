"""The second-order scheme and the step-size control (docs/numerics.md §15, issue 10): order in τ, the local-error
estimate's formulas, the identities BE ≡ LH and LH(2/3) ≡ NSH under BDF2, adaptive runs."""
import math

import numpy as np
import pytest

import lipidflow
from lipidflow.models import (BEParams, HydrodynamicSurfaceLandauHelfrich, LHParams, NSHParams,
                              SurfaceBerisEdwards, SurfaceNavierStokesHelfrich)
from lipidflow.models.maps import be_to_lh
from lipidflow.timestepping.schemes import BDF2
from lipidflow.timestepping.error import extrapolation_weights, milne_factor

from tests.conftest import STEPPERS
from tests.physics.identities import beta0, pair
from tests.physics.test_order_models import _compare_trajectories

T = 0.4


def bdf2_coefficients(omega):
    """(α₀, α₁, α₂) of the registered BDF2 at the step ratio ω (ω = 0: its BDF1 start-up)."""
    a = BDF2().alphas([1.0, 1.0 / omega] if omega else [1.0])
    return (*a, 0.0) if len(a) == 2 else a


def _l2_mode(scheme, n=None, rho=0.0, adaptive=None):
    """U_H and the volume at t = T/4, …, T of the l = 2 mode (amplitude 0.3) on a coarse sphere (fixed τ: without
    the graded start, the solution has no initial layer and the test measures the scheme alone)."""
    time = ({"dt": T / n, "t_end": T, "scheme": scheme, "adaptive": False, "startup_levels": 0} if n
            else {"t_end": T, "scheme": scheme, **adaptive})
    cfg = lipidflow.parse_config({"surface": {"shape": "sphere", "maxh": 0.45,
                                              "perturbation": [{"l": 2, "m": 0, "amplitude": 0.3}]},
                                  "model": {"name": "nsh", "rho": rho}, "time": time})
    sim = lipidflow.build_simulation(cfg)
    rec = []
    sim.add_callback(lambda s: rec.append([s.diagnostics["U_H"], s.diagnostics["volume"]]),
                     lipidflow.TimeInterval(T / 4))
    sim.run()
    return np.array(rec), sim


def test_bdf2_coefficients_are_consistent():
    """Σα = 0 and Σα·(t_i − t_{n+1}) = τ (exact for linear u) for any ω; ω = 0 is backward Euler."""
    for om in (0.0, 0.5, 1.0, 2.0):
        a0, a1, a2 = bdf2_coefficients(om)
        tau = 1.0
        assert a0 + a1 + a2 == pytest.approx(0.0, abs=1e-14)
        ts = [0.0, -tau, -tau - (tau / om if om else 0.0)]
        assert a0 * ts[0] + a1 * ts[1] + (a2 * ts[2] if om else 0.0) == pytest.approx(tau)
        if om:   # exact for quadratics: Σα t_i² = 2 t_{n+1} τ = 0
            assert a0 * ts[0] ** 2 + a1 * ts[1] ** 2 + a2 * ts[2] ** 2 == pytest.approx(0.0, abs=1e-12)
    assert bdf2_coefficients(0.0) == (1.0, -1.0, 0.0)


def test_extrapolation_and_milne_factor():
    """The predictor reproduces polynomials of its degree; the Milne factors are 1/3 (Euler) and 2/11 (BDF2)
    at constant τ, and the BDF2 estimate LTE ≈ f·(q − q̂) matches the true local error of u' = λu."""
    taus = [0.3, 0.2, 0.5]
    t_next, ts = 0.0, [-0.3, -0.5, -1.0]
    for deg in (1, 2):
        w = extrapolation_weights(taus[:deg + 1])
        for p in range(deg + 1):
            assert sum(wi * t**p for wi, t in zip(w, ts)) == pytest.approx(t_next**p, abs=1e-12)
    assert milne_factor(1, [0.1, 0.1]) == pytest.approx(1 / 3)
    assert milne_factor(2, [0.1, 0.1, 0.1]) == pytest.approx(2 / 11)
    lam, tau = -0.7, 0.05
    for om in (1.0, 1.6):
        t1 = tau / om
        ts = np.array([0.0, -t1, -2 * t1])         # t^n, t^{n−1}, t^{n−2} (the last two steps of size τ/ω)
        u = np.exp(lam * ts)
        a0, a1, a2 = bdf2_coefficients(om)
        u_new = -(a1 * u[0] + a2 * u[1]) / (a0 - tau * lam)      # one BDF2 step from exact history
        true = u_new - math.exp(lam * tau)
        w = extrapolation_weights([tau, t1, t1])
        est = milne_factor(2, [tau, t1, t1]) * (u_new - sum(wi * ui for wi, ui in zip(w, u)))
        assert est == pytest.approx(true, rel=0.15)


def _eoc(errors):
    n = np.arange(len(errors))
    return -np.polyfit(n, np.log2(errors), 1)[0]


def test_bdf2_is_second_order_on_the_l2_mode():
    """Stokes (ρ = 0) l = 2 mode, τ = T/16, T/32, T/64 against T/256, errors = max over t = T/4, …, T: the
    volume converges at a fitted rate ≥ 1.8 (measured 1.91), U_H at ≥ 1.7 (measured 1.82: its later-time
    errors are still pre-asymptotic, EOC 1.1 → 1.75 at t = 0.3); Euler at τ = T/64 has ≥ 10× the error."""
    ref, _ = _l2_mode("bdf2", 256)
    err = np.array([np.abs(_l2_mode("bdf2", n)[0] - ref).max(axis=0) for n in (16, 32, 64)])
    rate_U, rate_V = _eoc(err[:, 0]), _eoc(err[:, 1])
    assert rate_V >= 1.8 and rate_U >= 1.7, (err, rate_U, rate_V)
    err_euler = np.abs(_l2_mode("euler", 64)[0] - ref).max(axis=0)
    assert np.all(err_euler > 10 * err[-1]), (err_euler, err[-1])


def test_adaptive_bdf2_rejects_too_large_a_step_and_meets_the_tolerance():
    """A first step dt = 0.02 is too large for tol = 1e-5: the second step (the first with an estimate) is rejected
    and recomputed with a smaller τ; τ then grows, t_end is hit exactly, and the 100× smaller tol gives a smaller
    error in U_H(T) (against fixed τ = T/256) with more steps."""
    ref, _ = _l2_mode("bdf2", 256)
    res = {}
    for tol, dt in ((1e-3, 1e-3), (1e-5, 0.02)):
        rec, sim = _l2_mode("bdf2", adaptive={"adaptive": True, "tol": tol, "dt": dt, "dt_max": 0.2})
        res[tol] = (abs(rec[-1, 0] - ref[-1, 0]), sim)
    err_loose, sim = res[1e-3]
    err_tight, sim_tight = res[1e-5]
    for s in (sim, sim_tight):
        assert s.clock.t == pytest.approx(T, abs=1e-12)
    assert sim_tight.summary_items()["rejected_steps"] >= 1
    assert err_tight < err_loose / 3, (err_tight, err_loose)
    assert sim_tight.clock.step > sim.clock.step


@pytest.mark.parametrize("immobility,xi", [("jaumann", 0.0), ("material", 0.4)])
def test_be_equals_lh_under_consistency_with_bdf2(immobility, xi):
    be = BEParams(L=0.1, a=0.0, b=-27.0, c=13.5, immobility=immobility, xi=xi)
    a, b = pair(SurfaceBerisEdwards(be), HydrodynamicSurfaceLandauHelfrich(be_to_lh(be)), beta0(),
                stepper=STEPPERS["bdf2"])
    _compare_trajectories(a, b, steps=10)


def test_lh_with_frozen_beta_equals_nsh_with_bdf2():
    lh = LHParams(L=0.1, kappa=0.2, kappa_bar=0.2, H0=-1.77, H0_hat=0.3, varpi=1.0, immobility="material", xi=0.6)
    nsh = NSHParams(kappa=0.2, H0=-1.77, immobility="material", xi=0.6)
    a, b = pair(HydrodynamicSurfaceLandauHelfrich(lh, freeze_beta=True), SurfaceNavierStokesHelfrich(nsh), 2 / 3,
                stepper=STEPPERS["bdf2"])
    _compare_trajectories(a, b, steps=10, keys=("E_kin", "U_H", "area", "volume", "dissipation"))


def test_adaptive_euler_uses_the_first_order_estimate():
    """Step-size control works with the Euler scheme too (order-1 Milne estimate on X·ν): t_end is hit exactly,
    and a 10× smaller tol needs ≈ √10× the steps, as for a first-order scheme (measured 17 / 40 / 131 steps at
    tol 1e-4 / 1e-5 / 1e-6)."""
    steps = {}
    for tol in (1e-4, 1e-5):
        _, sim = _l2_mode("euler", rho=1.0, adaptive={"adaptive": True, "tol": tol, "dt": 1e-3, "dt_max": 0.1})
        assert sim.clock.t == pytest.approx(T, abs=1e-12)
        assert sim.stepper.estimator.order == 1
        steps[tol] = sim.clock.step
    assert steps[1e-5] > 2 * steps[1e-4], steps


def test_reparametrize_keeps_the_shape_and_carries_the_fields():
    """BGN passes with V = 0 move the nodes tangentially: area and volume change by O(h³) only, a field that is a
    function of the position (here V = X) is carried to the new nodes (it stays ≈ X there), and the scheme keeps
    its history (the next step is a BDF2 step, with d carried too)."""
    import ngsolve as ngs

    from lipidflow.diagnostics.energies import max_norm
    from lipidflow.geometry.surfaces import Perturbation, sphere

    s = sphere(1.0, 0.4, [Perturbation(3, 2, 0.3)])
    st = STEPPERS["bdf2"](SurfaceNavierStokesHelfrich(NSHParams()), s, 1e-2)
    st.initialize(redistribute=0)           # leave the nodes where the radial map put them
    st.state.V.Set(s.position, definedon=s.mesh.Boundaries(".*"))
    A, vol = s.area(), s.volume()
    X0 = s.vertex_positions().copy()
    st.reparametrize(passes=3)
    moved = np.abs(s.vertex_positions() - X0).max()
    assert moved > 1e-3                     # the nodes did move
    assert abs(s.area() / A - 1) < 1e-4 and abs(s.volume() / vol - 1) < 1e-4
    # carried: V(x_new) ≈ x_new; not carried it would be off by the node motion
    assert max_norm(s, st.state.V - s.position) < 0.1 * moved
    st.state.V.vec[:] = 0.0
    st.step()
    filled = st.history.filled
    st.reparametrize(passes=1)
    assert st.history.filled == filled == 1
    st.step()
    assert len(st.alphas) == 3                                    # BDF2, not a restart with BDF1


def test_adaptive_bdf2_estimates_v_from_the_fifth_step_on():
    """With inertia (ρ = 1) the BDF2 estimate counts V, but only once the extrapolation no longer reaches V¹ (which
    satisfies the constraint on Γ⁰, not Γ¹: a τ-independent jump that drove τ to dt_min when V counted from the
    start): steps 2–4 estimate X·ν only, steps ≥ 5 X·ν and V; τ never falls to dt_min and the V part dominates
    (the local error of V is the larger one for this second-order-in-time system)."""
    cfg = lipidflow.parse_config({"surface": {"shape": "sphere", "maxh": 0.45,
                                              "perturbation": [{"l": 2, "m": 0, "amplitude": 0.3}]},
                                  "model": {"name": "nsh", "rho": 1.0},
                                  "time": {"t_end": 0.1, "scheme": "bdf2", "adaptive": True, "tol": 1e-4,
                                           "dt": 1e-3, "dt_min": 1e-5, "dt_max": 0.2}})
    sim = lipidflow.build_simulation(cfg)
    parts = []
    sim.add_callback(lambda s: parts.append(dict(s.stepper.estimator.parts)))
    sim.run()
    assert len(parts) >= 8, len(parts)
    assert [sorted(p) for p in parts[1:4]] == [["X"]] * 3, parts[:5]
    assert all(sorted(p) == ["V", "X"] for p in parts[4:]), parts[4:]
    assert all(p["V"] > p["X"] for p in parts[4:]), parts[4:]
    assert sim.summary_items().get("dt_min_accepts", 0) == 0
