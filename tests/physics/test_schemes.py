"""The scheme contract (issue 21; docs/numerics.md §15): every registered scheme has its order on the l = 2 mode
with every smooth-in-time mesh motion, keeps the energy law with a residual that shrinks with τ, starts at the
lower order and is registered for the config. Restart bit-identity runs for every scheme in
tests/cli/test_restart.py, translation and rotation in tests/physics/test_nsh_equilibria.py."""
import ngsolve as ngs
import numpy as np
import pytest

import lipidflow
from lipidflow.discretization.spaces import BND
from lipidflow.timestepping.schemes import BDF1, BDF2, Scheme, get_scheme, register_scheme, scheme_names

T = 0.4


def _mode(scheme, n, motion="area", rho=0.0, startup=0, reparametrize_dt=None, relaxation=None):
    """U_H and the volume at t = T/4, …, T, and the energy rows, of the l = 2 mode (amplitude 0.3), fixed τ = T/n
    (``startup`` halvings of the first step: none by default, the solution has no initial layer)."""
    cfg = lipidflow.parse_config({"surface": {"shape": "sphere", "maxh": 0.45,
                                              "perturbation": [{"l": 2, "m": 0, "amplitude": 0.3}]},
                                  "model": {"name": "nsh", "rho": rho},
                                  "time": {"dt": T / n, "t_end": T, "scheme": scheme, "adaptive": False,
                                           "startup_levels": startup},
                                  "mesh": {"motion": motion, "reparametrize_dt": reparametrize_dt,
                                           "tangential_relaxation": relaxation}})
    sim = lipidflow.build_simulation(cfg)
    rec, rows = [], []
    sim.add_callback(lambda s: rec.append([s.diagnostics["U_H"], s.diagnostics["volume"]]),
                     lipidflow.TimeInterval(T / 4))
    sim.add_callback(lambda s: rows.append((s.row["energy_residual"], s.row["dissipation"])))
    sim.run()
    return np.array(rec), np.array(rows)


def _rate(errors):
    return -np.polyfit(np.arange(len(errors)), np.log2(errors), 1)[0]


@pytest.mark.parametrize("scheme", scheme_names())
def test_every_scheme_has_its_order_with_the_area_motion(scheme):
    """Stokes l = 2 mode, τ = T/16, T/32, T/64 against T/256: the volume (a function of the shape only, not of the
    parametrisation) converges at the scheme's order (fitted rate ≥ order − 0.25; measured: euler 1.0, bdf2 1.9)."""
    order = get_scheme(scheme).order
    ref, _ = _mode(scheme, 256)
    err = np.array([np.abs(_mode(scheme, n)[0] - ref).max(axis=0) for n in (16, 32, 64)])
    assert _rate(err[:, 1]) >= order - 0.25, (scheme, err)


@pytest.mark.parametrize("scheme", scheme_names())
def test_every_scheme_keeps_the_energy_law(scheme):
    """Inertial l = 2 mode: energy_residual = ∂_τE + D (the scheme's own difference quotient of E) balances the
    dissipation: its mean over t ≥ T/4 is within 15 % of max D, and it is converged in τ (changes by < 2 % of max D
    from τ = T/40 to T/80, both ≤ the default tangential relaxation time 0.01, so the node motion is the same
    function of the shape): what is left is the space error of this coarse mesh (measured +2.9 % Euler, +3.5 %
    BDF2 at maxh 0.45; +10 % without the tangential relaxation; docs/numerics.md §8). A wrong D (sign, factor) or
    a wrong ∂_τE fails both."""
    mean = {}
    for n in (40, 80):
        _, rows = _mode(scheme, n, rho=1.0)
        t = np.arange(1, len(rows)) * T / n
        r, D = rows[1:, 0], rows[1:, 1]
        mean[n] = r[t >= T / 4].mean() / D.max()
    assert abs(mean[40]) < 0.15 and abs(mean[80]) < 0.15, mean
    assert abs(mean[80] - mean[40]) < 0.02, mean


def test_graded_start_takes_the_first_step_in_halvings_and_is_more_accurate():
    """time.startup_levels = m: the first step τ is taken as τ/2^m, τ/2^m, τ/2^{m−1}, …, τ/2 (each the time reached),
    then τ: the run is on the grid t = nτ from step m + 1 on. On the Stokes l = 2 mode (τ = T/16, BDF2) the start is
    then more accurate against τ = T/256 (measured without the tangential relaxation: the volume error 5.8e-6 with
    m = 4, 8.1e-5 with m = 0)."""
    cfg = lipidflow.parse_config({"surface": {"shape": "sphere", "maxh": 0.6},
                                  "time": {"dt": 0.08, "t_end": 0.16, "adaptive": False, "startup_levels": 3}})
    sim = lipidflow.build_simulation(cfg)
    dts = []
    sim.add_callback(lambda s: dts.append((s.clock.t, s.row["dt"])))
    sim.run()
    assert np.allclose([d for _, d in dts], [0.01, 0.01, 0.02, 0.04, 0.08])
    assert dts[3][0] == pytest.approx(0.08, abs=1e-15) and sim.clock.t == pytest.approx(0.16, abs=1e-15)
    assert get_scheme("bdf2").startup_levels > 0 and get_scheme("euler").startup_levels == 0   # the paper's Euler
    # after the start the rule leaves τ alone: a failure policy's halved τ is kept (time.on_failure = "halve_dt")
    from types import SimpleNamespace
    from lipidflow.loop import GradedStart

    fake = SimpleNamespace(clock=SimpleNamespace(t=0.0), stepper=SimpleNamespace(dt=None))
    fake.stepper.set_dt = lambda dt: setattr(fake.stepper, "dt", dt)
    rule = GradedStart(0.08, 3)
    for t, expected in ((0.01, 0.01), (0.04, 0.04), (0.08, 0.08)):
        fake.clock.t = t
        assert rule.judge(fake, None) and fake.stepper.dt == pytest.approx(expected)
    fake.clock.t, fake.stepper.dt = 0.12, 0.04
    rule.judge(fake, None)
    assert fake.stepper.dt == 0.04
    # without the tangential relaxation: its cap T = max(T_r, τ) would make the node motion of the τ/2^m steps
    # differ from that of the τ = T/16 > T_r steps, a space effect mixed into this time-error comparison
    ref, _ = _mode("bdf2", 256, startup=4, relaxation=0.0)
    graded = np.abs(_mode("bdf2", 16, startup=4, relaxation=0.0)[0] - ref).max(axis=0)
    plain = np.abs(_mode("bdf2", 16, startup=0, relaxation=0.0)[0] - ref).max(axis=0)
    assert graded[1] < 0.5 * plain[1], (graded, plain)


def test_reparametrization_keeps_the_order_and_the_shape():
    """mesh.reparametrize_dt = T/8: a BGN pass with every field and history level carried to the new nodes at each
    multiple of T/8 (τ-independent, so the space discretisation does not depend on τ). BDF2 on the Stokes l = 2 mode
    keeps its order in the volume (fitted rate ≥ 1.75 against T/256 with the same reparametrisation; measured 1.9)
    and the nodes moved (the run differs from the one without)."""
    ref, _ = _mode("bdf2", 256, reparametrize_dt=T / 8)
    err = np.array([np.abs(_mode("bdf2", n, reparametrize_dt=T / 8)[0] - ref).max(axis=0) for n in (16, 32, 64)])
    assert _rate(err[:, 1]) >= 1.75, err
    plain, _ = _mode("bdf2", 64)
    assert np.abs(plain - _mode("bdf2", 64, reparametrize_dt=T / 8)[0]).max() > 1e-9


def test_bdf2_starts_with_bdf1_and_registered_schemes_reach_the_config():
    """With one level of history BDF2 is BDF1 (coefficients and extrapolation); a registered scheme is accepted
    by the config and an unregistered name is refused naming the registered ones."""
    assert BDF2().alphas([0.1]) == BDF1().alphas([0.1]) and BDF2().extrapolation([0.1]) == (1.0,)
    for omega in (0.5, 1.0, 2.0):
        a = BDF2().alphas([1.0, 1.0 / omega])
        assert sum(a) == pytest.approx(0.0, abs=1e-14)
        assert a[1] * -1.0 + a[2] * -(1.0 + 1.0 / omega) == pytest.approx(1.0)   # Σα_i(t_i − t^{n+1}) = τ

    class Leapfrog(BDF1):      # a stand-in: only the registry is under test
        name = "test_scheme"

    register_scheme(Leapfrog)
    try:
        assert lipidflow.parse_config({"time": {"scheme": "test_scheme"}}).time.scheme == "test_scheme"
    finally:
        from lipidflow.timestepping import schemes
        schemes._REGISTRY.classes.pop("test_scheme")
    with pytest.raises(lipidflow.ConfigError, match="time.scheme"):
        lipidflow.parse_config({"time": {"scheme": "test_scheme"}})
    assert issubclass(BDF2, Scheme)


def _coarse_paper_run(relaxation):
    """The paper experiment on maxh 0.5 (fixed τ = 2e-3, BDF2, t ≤ 0.3): the largest |V| and the largest area
    where the P2 normal field N of the curved elements has turned away from ν (ν·N < 0.5) over the run."""
    cfg = lipidflow.parse_config({"surface": {"shape": "sphere", "maxh": 0.5,
                                              "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
                                  "model": {"name": "nsh", "kappa": 0.2},
                                  "time": {"dt": 2e-3, "t_end": 0.3, "adaptive": False},
                                  "mesh": {"tangential_relaxation": relaxation}})
    sim = lipidflow.build_simulation(cfg)
    s = sim.stepper.surface
    N = ngs.GridFunction(sim.stepper.Xs)
    worst = {"speed": 0.0, "turned": 0.0}

    def watch(sim_):
        N.Set(s.normal, definedon=s.mesh.Boundaries(BND))
        turned = float(s.integrate(ngs.IfPos(0.5 - ngs.InnerProduct(N, s.normal), 1.0, 0.0)))
        worst["speed"] = max(worst["speed"], sim_.row["max_speed"])
        worst["turned"] = max(worst["turned"], turned)
        if sim_.row["max_speed"] > 20:
            sim_.request_stop("blown up")

    sim.add_callback(watch)
    try:
        sim.run()
    except (Exception, KeyboardInterrupt):   # noqa: BLE001 - a blown-up run fails or is stopped; its record stays
        pass
    return worst


def test_tangential_relaxation_keeps_coarse_curved_elements_from_turning_over():
    """docs/numerics.md §15.1: without the tangential relaxation the area motion lets the curved P2 elements of the
    paper experiment at maxh 0.5 turn over (ν·N < 0 from t ≈ 0.24) and the run blows up (max |V| 85 at t ≈ 0.27,
    measured); with the default T_r = 0.01 no element turns and |V| stays ≤ 2.8 (measured)."""
    relaxed = _coarse_paper_run(None)
    assert relaxed["turned"] == 0.0 and relaxed["speed"] < 4.0, relaxed
    plain = _coarse_paper_run(0.0)
    assert plain["turned"] > 0.0 and plain["speed"] > 10.0, plain


def _retried_estimates(area_relaxation):
    """Local-error estimates of step 5 of the adaptive paper experiment at maxh 0.5, retried from the same state with
    τ = 2e-3 and 5e-4 (what a rejection does); ``area_relaxation`` None: the adaptive default."""
    cfg = {"surface": {"shape": "sphere", "maxh": 0.5, "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
           "model": {"name": "nsh", "kappa": 0.2}, "time": {"t_end": 1.0, "dt": 1e-3}}
    if area_relaxation is not None:
        cfg["constraints"] = {"area_relaxation_time": area_relaxation}
    sim = lipidflow.build_simulation(lipidflow.parse_config(cfg))
    for _ in range(4):
        sim.step()
    st = sim.stepper
    snap = st.state_arrays()
    out = []
    for tau in (2e-3, 5e-4):
        st.load_state(snap)
        st.set_dt(tau)
        st.step()
        out.append(st.local_error)
    return out


def test_area_feedback_of_adaptive_runs_leaves_no_floor_in_the_estimate():
    """docs/numerics.md §13: the per-step area rule (T_A = 0) turns the area drift δ of the last step into
    Div_C V = δ/τ, so a retry with a smaller τ gets a larger V jump and its error estimate does not fall (measured:
    1.28e-3 at τ = 2e-3, 2.02e-3 at 5e-4); the adaptive default (the PI loop, T_A = 0.02) has no 1/τ term
    (measured: 7.9e-4 → 2.8e-4)."""
    default = _retried_estimates(None)
    assert default[1] < 0.5 * default[0], default
    per_step = _retried_estimates(0.0)
    assert per_step[1] > 0.8 * per_step[0], per_step


def test_area_relaxation_default_is_the_loop_for_adaptive_runs_and_the_per_step_rule_at_fixed_tau():
    from lipidflow.build import ADAPTIVE_AREA_RELAXATION, area_relaxation_time

    def resolved(time, constraints=None):
        return area_relaxation_time(lipidflow.parse_config({"time": time, **({"constraints": constraints}
                                                                            if constraints else {})}))
    assert resolved({"adaptive": True}) == ADAPTIVE_AREA_RELAXATION > 0
    assert resolved({"adaptive": False}) == 0.0
    assert resolved({"adaptive": True}, {"area_relaxation_time": 0.0}) == 0.0
    assert resolved({"adaptive": False}, {"area_relaxation_time": 0.1}) == 0.1
