"""NSH model on spheres: docs/numerics.md T2 (static sphere, pressure), T5 (translation), rigid rotation (δ switch)."""
import math

import numpy as np
import ngsolve as ngs
import pytest

from lipidflow.timestepping.schemes import scheme_names

from lipidflow.diagnostics.energies import evaluate, max_norm
from lipidflow.geometry.surfaces import sphere


@pytest.mark.parametrize("scheme", scheme_names())
@pytest.mark.parametrize("R,H0,rho", [(1.0, 0.0, 1.0), (1.5, 0.0, 1.0), (1.128, -1.77, 1.0), (1.0, 0.7, 0.0)])
def test_static_sphere_stays_at_rest_with_predicted_pressure(make_stepper, R, H0, rho, scheme):
    """T2: a sphere is an equilibrium for any H0; the modulo-P pressure balances the bending stress:
    (p̃ + κ(H−H0)/R) Div_C W = 0 with II = −P/R, H = −2/R  ⇒  p̃ = κ(2/R + H0)/R."""
    kappa = 0.2
    s = sphere(R, 0.25 * R)
    st = make_stepper(s, 1e-2, kappa=kappa, H0=H0, rho=rho, scheme=scheme)
    # V⁰ = 0 is not the discrete equilibrium (which has an O(h²) spurious flow): Euler damps the start-up
    # transient within a few steps, BDF2 resolves it (max|V| 1.2e-2 at step 5, 8e-4 at step 35 for R = 1.5)
    for _ in range(5 if scheme == "euler" else 20):
        st.step()
    p_mean = s.integrate(st.state.p) / s.area()
    p_exact = kappa * (2 / R + H0) / R
    scale = kappa * 2 / R**2  # size of the individual stress terms
    assert abs(p_mean - p_exact) < 0.03 * scale, (p_mean, p_exact)
    assert max_norm(s, st.state.V) < 5e-3 * math.sqrt(kappa) / R
    assert abs(s.integrate(st.state.H) / s.area() + 2 / R) < 1e-3 / R
    assert abs(s.area() / st.state.A0 - 1) < 1e-8


def test_pressure_prediction_is_not_trivially_satisfied(make_stepper):
    """Guard for the test above: changing κ changes p̃ proportionally (so the assertion has teeth)."""
    s1, s2 = sphere(1.0, 0.3), sphere(1.0, 0.3)
    a, b = make_stepper(s1, 1e-2, kappa=0.2), make_stepper(s2, 1e-2, kappa=0.4)
    a.step(), b.step()
    pa, pb = s1.integrate(a.state.p) / s1.area(), s2.integrate(b.state.p) / s2.area()
    assert pb / pa == pytest.approx(2.0, rel=1e-2)


@pytest.mark.parametrize("scheme", scheme_names())
def test_uniform_velocity_translates_without_dissipation(make_stepper, scheme):
    """T5: V⁰ = a on a sphere ⇒ V^n = a, X moves by a t, D = 0, E_kin constant."""
    a = np.array([0.1, -0.05, 0.02])
    s = sphere(1.0, 0.3)
    st = make_stepper(s, 1e-2, velocity=tuple(a), scheme=scheme)
    c0 = np.array(s.integrate(s.position)) / s.area()
    E0 = evaluate(st.model, st.surface, st.state)["E_kin"]
    n = 10
    for _ in range(n):
        st.step()
    V_mean = np.array(s.integrate(st.state.V)) / s.area()
    c1 = np.array(s.integrate(s.position)) / s.area()
    assert np.allclose(V_mean, a, atol=1e-6)
    assert np.allclose(c1 - c0, a * n * 1e-2, atol=1e-6)
    assert max_norm(s, st.state.V - ngs.CF(tuple(a))) < 1e-2 * np.linalg.norm(a)  # static-sphere discretisation level
    assert st.state.dissipation < 1e-3 * E0  # only the static-sphere spurious flow dissipates
    assert evaluate(st.model, st.surface, st.state)["E_kin"] == pytest.approx(E0, rel=1e-5)


@pytest.mark.parametrize("scheme", scheme_names())
@pytest.mark.parametrize("immobility", ["jaumann", "material"])
def test_rigid_rotation_conserved_by_jaumann_damped_by_material(make_stepper, immobility, scheme):
    """V⁰ = ω × X on the unit sphere. Jaumann (δ=0): a rigid rotation costs nothing, E_kin stays.
    Material (δ=1): η_IM = 2M n(V), n(ω×X) = −ω×ν, so ρ ċ = −2M c and backward Euler gives
    E_kin^n = E_kin^0 (1 + 2Mτ/ρ)^(−2n); BDF2 (its first step BDF1) the amplification of
    c^{n+1}(3/2 + 2Mτ/ρ) − 2c^n + c^{n−1}/2 = 0."""
    M, rho, tau, n = 1.0, 1.0, 1e-2, 10
    s = sphere(1.0, 0.3)
    st = make_stepper(s, tau, angular_velocity=(0.0, 0.0, 0.5), immobility=immobility, M=M, rho=rho, scheme=scheme)
    E0 = evaluate(st.model, st.surface, st.state)["E_kin"]
    for _ in range(n):
        st.step()
    E = evaluate(st.model, st.surface, st.state)["E_kin"]
    k = 2 * M * tau / rho
    if scheme == "euler":
        c = (1 + k) ** (-n)
    else:
        c_prev, c = 1.0, 1.0 / (1 + k)
        for _ in range(n - 1):
            c_prev, c = c, (2 * c - c_prev / 2) / (1.5 + k)
    expected = E0 if immobility == "jaumann" else E0 * c**2
    assert E == pytest.approx(expected, rel=2e-3)
