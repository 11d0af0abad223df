"""BE and LH models: discrete identities (BE ≡ LH under eq. consistency, LH(β ≡ 2/3) ≡ NSH), energy law,
equilibrium β on a sphere (docs/numerics.md §4, §7, §8, §10; issue 3 verification list)."""
import math

import numpy as np
import pytest

from lipidflow.timestepping.schemes import scheme_names
from scipy.optimize import brentq

from lipidflow.diagnostics.energies import evaluate
from lipidflow.geometry.surfaces import Perturbation, sphere
from lipidflow.models import (BEParams, HydrodynamicSurfaceLandauHelfrich, LHParams, NSHParams,
                              SurfaceBerisEdwards, SurfaceNavierStokesHelfrich)
from lipidflow.models.maps import be_to_lh
from lipidflow.timestepping.ale import ALEStepper
from tests.conftest import STEPPERS

from tests.physics.identities import assembled as _assembled, beta0 as _beta0, pair as _pair  # noqa: E402
from tests.physics.identities import positions as _positions, rel as _rel  # noqa: E402


def _compare_systems(a, b, tol=1e-12):
    sa, sb = _assembled(a), _assembled(b)
    for k in sa:
        if hasattr(sa[k], "toarray"):
            d = abs(sa[k] - sb[k]).max() / abs(sb[k]).max()
        else:
            d = _rel(sa[k], sb[k])
        assert d < tol, (k, d)


def _compare_trajectories(a, b, steps=20, tol=1e-8, keys=("E_total", "E_kin", "U_H", "area", "volume", "dissipation")):
    for _ in range(steps):
        a.step()
        b.step()
    da, db = evaluate(a.model, a.surface, a.state), evaluate(b.model, b.surface, b.state)
    for k in keys:
        assert abs(da[k] - db[k]) <= tol * max(abs(db[k]), 1e-12), (k, da[k], db[k])
    assert _rel(_positions(a), _positions(b)) < tol
    if a.substeps and b.substeps:
        assert _rel(a.state.fields["beta"].vec.FV().NumPy(), b.state.fields["beta"].vec.FV().NumPy()) < tol
    assert _rel(a.state.V.vec.FV().NumPy(), b.state.V.vec.FV().NumPy()) < tol * 10  # V ~ 0 in places: absolute scale


@pytest.mark.parametrize("immobility,xi", [("jaumann", 0.0), ("material", 0.4)])
def test_be_equals_lh_under_consistency(immobility, xi):
    """eq. consistency: BE (own stress and molecular force) and LH with the mapped parameters assemble the same
    systems to round-off and follow the same trajectory (≤ 1e-8 relative over 20 steps)."""
    be = BEParams(L=0.1, a=0.0, b=-27.0, c=13.5, immobility=immobility, xi=xi)
    a, b = _pair(SurfaceBerisEdwards(be), HydrodynamicSurfaceLandauHelfrich(be_to_lh(be)), _beta0())
    _compare_systems(a, b)
    _compare_trajectories(a, b)
    # and the energies agree term by term (U_EL + U_TH = U_LH, docs/numerics.md §10)
    assert evaluate(a.model, a.surface, a.state)["E_pot"] == pytest.approx(evaluate(b.model, b.surface, b.state)["E_pot"], rel=1e-10)


def test_be_and_lh_differ_when_consistency_is_broken():
    """Guard: the identity test above can fail — H0 ≠ 0 changes the LH system."""
    be = BEParams(L=0.1)
    lh = be_to_lh(be)
    from dataclasses import replace

    a, b = _pair(SurfaceBerisEdwards(be), HydrodynamicSurfaceLandauHelfrich(replace(lh, H0=-0.5)), _beta0())
    with pytest.raises(AssertionError):
        _compare_systems(a, b)


@pytest.mark.parametrize("H0,immobility,xi", [(0.0, "jaumann", 0.0), (-1.77, "material", 0.6)])
def test_lh_with_frozen_beta_equals_nsh(H0, immobility, xi):
    """LH with β held at 2/3 is eq. H_R3: 9κ/4 β² = κ, u₀ = H0, ∇β = 0, 9M/2 β² = 2M, υ(1+ξβ/2)² = ν̃."""
    lh = LHParams(L=0.1, kappa=0.2, kappa_bar=0.2, H0=H0, H0_hat=0.3, varpi=1.0, immobility=immobility, xi=xi)
    nsh = NSHParams(kappa=0.2, H0=H0, immobility=immobility, xi=xi)
    a, b = _pair(HydrodynamicSurfaceLandauHelfrich(lh, freeze_beta=True), SurfaceNavierStokesHelfrich(nsh), 2 / 3)
    sa, sb = _assembled(a), _assembled(b)
    for k in ("A", "f"):
        d = (abs(sa[k] - sb[k]).max() / abs(sb[k]).max()) if k == "A" else _rel(sa[k], sb[k])
        assert d < 1e-12, (k, d)
    _compare_trajectories(a, b, keys=("E_kin", "U_H", "area", "volume", "dissipation"))
    # the LH energy at β ≡ 2/3 is the Helfrich energy plus the constants −κ̄∫K_h = −4πκ̄ and −ϖ|Γ|
    da, db = evaluate(a.model, a.surface, a.state), evaluate(b.model, b.surface, b.state)
    assert da["E_bending"] + da["E_elastic"] == pytest.approx(db["E_pot"], rel=1e-8)
    assert da["E_gaussian"] == pytest.approx(-4 * math.pi * lh.kappa_bar, rel=1e-5)  # quadrature order 8 vs 16
    assert da["E_double_well"] == pytest.approx(-lh.varpi * da["area"], rel=1e-10)


def _energy_run(model, tau, T, maxh=0.3, pert=(Perturbation(3, 2, 0.2),)):
    st = ALEStepper(model, sphere(1.0, maxh, list(pert)), tau)
    st.initialize()
    d = evaluate(st.model, st.surface, st.state)
    E, r = [d["E_total"]], []
    for _ in range(int(round(T / tau))):
        st.step()
        d = evaluate(st.model, st.surface, st.state)
        r.append((d["E_total"] - E[-1]) / tau + d["dissipation"])
        E.append(d["E_total"])
    return np.array(E), np.array(r)


MODELS = {
    "be": lambda: SurfaceBerisEdwards(BEParams()),
    "lh": lambda: HydrodynamicSurfaceLandauHelfrich(LHParams(kappa=0.2, kappa_bar=0.2, H0=-1.77, L=0.1)),
}


@pytest.mark.parametrize("name", list(MODELS))
def test_energy_decreases_and_energy_law_residual_shrinks_with_tau(name):
    """(E^{n+1} − E^n)/τ + D^{n+1} → 0 as τ → 0 (D with the β-rate part (3/2)m_β‖β̇‖²); E non-increasing.
    Measured (maxh 0.3, l=3 A=0.2, t ≤ 0.05): BE mean|r| 0.132 / 0.063 / 0.043 at τ = 1e-2 / 5e-3 / 2.5e-3."""
    E1, r1 = _energy_run(MODELS[name](), 1e-2, 0.05)
    E2, r2 = _energy_run(MODELS[name](), 5e-3, 0.05)
    for E in (E1, E2):
        assert np.all(np.diff(E) < 1e-10 * abs(E[0]))
    assert np.mean(np.abs(r2)) < 0.75 * np.mean(np.abs(r1)), (np.mean(np.abs(r1)), np.mean(np.abs(r2)))


def _g_be(beta, R, p: BEParams):
    H, K = -2 / R, 1 / R**2
    return -3 * p.L * (H**2 - 2 * K) - (2 * p.a + p.b * beta + 3 * p.c * beta**2)


def _g_lh(beta, R, p: LHParams):
    """(ω_0 + ω_κ̄ + ω_dw)/β from Table quantities_full_R3_mol, written out independently of the solver."""
    H, K = -2 / R, 1 / R**2
    dH = p.H0 - p.H0_hat
    w0 = -1.5 * p.kappa * (H - p.H0_hat - 1.5 * dH * beta) * (H - p.H0_hat - 3 * dH * beta)
    wdw = -(1 / 6) * (2 / 3 - beta) * (4 * p.a_hat * (1 / 3 - beta) - 243 * p.varpi * beta)
    return w0 + 3 * p.kappa_bar * K + wdw


def _stable_root(g, lo=0.3, hi=1.2):
    """The root of β g(β) = 0 in (lo, hi) where d/dβ (β g) < 0 (stable for m β̇ = β g)."""
    xs = np.linspace(lo, hi, 400)
    vals = [g(x) for x in xs]
    for x0, x1, v0, v1 in zip(xs[:-1], xs[1:], vals[:-1], vals[1:]):
        if v0 > 0 > v1:
            return brentq(g, x0, x1, xtol=1e-14)
    raise AssertionError("no stable root")


@pytest.mark.parametrize("scheme", scheme_names())
@pytest.mark.parametrize("name,R", [("be", 1.0), ("lh", 1.128)])
def test_uniform_beta_relaxes_to_stable_root_on_sphere(name, R, scheme):
    """On a sphere of radius R a uniform β obeys m β̇ = β g(β; −2/R, 1/R²) and relaxes to the stable root
    (BE, R = 1: 0.64365; LH, R = 1.128, H0 = −1.77: ≈ 0.683, docs/numerics.md §12)."""
    if name == "be":
        p = BEParams()
        model, g = SurfaceBerisEdwards(p), (lambda b: _g_be(b, R, p))
    else:
        p = LHParams(kappa=0.2, kappa_bar=0.2, H0=-1.77, L=0.1)
        model, g = HydrodynamicSurfaceLandauHelfrich(p), (lambda b: _g_lh(b, R, p))
    beta_eq = _stable_root(g)
    st = STEPPERS[scheme](model, sphere(R, 0.25 * R), 0.02)
    st.initialize(beta=0.55)
    for _ in range(60):
        st.step()
    d = evaluate(st.model, st.surface, st.state)
    assert abs(d["beta_mean"] - beta_eq) < 5e-4, (d["beta_mean"], beta_eq)
    assert d["beta_max"] - d["beta_min"] < 2e-3
    assert d["max_speed"] < 1e-2
