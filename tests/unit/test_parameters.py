"""Parameter module: double well (eq. DW), maps (eq. material_parameter_relation, eq. consistency), regimes."""
import math

import numpy as np
import pytest

from lipidflow.models import BEParams, LHParams, ParameterError
from lipidflow.models.beris_edwards import check_be
from lipidflow.models.maps import be_to_lh, lh_to_be
from lipidflow.models.landau_helfrich import check_lh, double_well, lh_to_ldg


def _d(f, x, h=1e-5):
    return (f(x + h) - f(x - h)) / (2 * h)


def _d2(f, x, h=1e-4):
    return (f(x + h) - 2 * f(x) + f(x - h)) / h**2


@pytest.mark.parametrize("varpi,a_hat", [(1.0, 0.0), (0.5, 0.0), (2.0, 0.0), (1.0, 1.0), (1.0, 10.0)])
def test_double_well_minimum_at_two_thirds(varpi, a_hat):
    f = lambda b: double_well(b, varpi, a_hat)  # noqa: E731
    assert f(2 / 3) == pytest.approx(-varpi, abs=1e-13)
    assert abs(_d(f, 2 / 3)) < 1e-8
    assert _d2(f, 2 / 3) > 0


def test_double_well_inflection_at_zero_only_for_a_hat_zero():
    f0 = lambda b: double_well(b, 1.0, 0.0)  # noqa: E731
    assert f0(0.0) == 0 and abs(_d(f0, 0.0)) < 1e-8 and abs(_d2(f0, 0.0)) < 1e-6
    # f0 = −27/2 β³ + O(β⁴): f'' changes sign at 0 (inflection, not an extremum)
    assert _d2(f0, -0.01) > 0 > _d2(f0, 0.01)
    fa = lambda b: double_well(b, 1.0, 1.0)  # noqa: E731
    assert abs(_d(fa, 0.0)) < 1e-8 and _d2(fa, 0.0) > 0  # â > 0: a minimum at the isotropic state


def _lh_density(p: LHParams, beta, k1, k2):
    H, K = k1 + k2, k1 * k2
    u0 = p.H0_hat + 1.5 * (p.H0 - p.H0_hat) * beta
    return 2.25 * beta**2 * (p.kappa / 2 * (H - u0) ** 2 - p.kappa_bar * K) + double_well(beta, p.varpi, p.a_hat)


def _ldg_density(c, beta, k1, k2):
    H, K = k1 + k2, k1 * k2
    return (c["k1"] * H * beta + (c["A"] + c["k2"] * H + c["l0"] * H**2 - 2 * c["l0_bar"] * K) / 2 * beta**2
            + (c["B"] + c["k3"] * H) / 3 * beta**3 + c["C"] / 4 * beta**4)


def test_lh_to_ldg_reproduces_the_energy_density():
    """eq. material_parameter_relation: the LdG density (eq. LdG_polarized) equals the LH density (eq. LH)."""
    rng = np.random.default_rng(1)
    p = LHParams(L=0.3, kappa=0.7, kappa_bar=0.4, H0=-1.3, H0_hat=0.4, varpi=1.7, a_hat=2.5)
    c = lh_to_ldg(p)
    assert c["l1"] == pytest.approx(1.5 * p.L)  # gradient part: l1/2 |∇β|² = 3L/4 |∇β|²
    for beta, k1, k2 in rng.normal(size=(20, 3)):
        assert _ldg_density(c, beta, k1, k2) == pytest.approx(_lh_density(p, beta, k1, k2), rel=1e-12, abs=1e-12)


def test_be_lh_maps_round_trip():
    be = BEParams(L=0.25, a=0.4, b=-30.0, c=-(3 * 0.4 - 30.0) / 2, M=0.3, xi=0.2, immobility="material")
    lh = be_to_lh(be)
    assert lh.kappa == lh.kappa_bar == 2 * be.L and lh.H0 == lh.H0_hat == 0
    back = lh_to_be(lh)
    assert back.immobility == be.immobility
    for k in ("L", "a", "b", "c", "M", "xi", "rho", "upsilon"):
        assert getattr(back, k) == pytest.approx(getattr(be, k), rel=1e-13)
    lh2 = LHParams(L=0.1, kappa=0.2, kappa_bar=0.2, varpi=1.3, a_hat=0.7)
    rt = be_to_lh(lh_to_be(lh2))
    assert (rt.varpi, rt.a_hat, rt.kappa, rt.kappa_bar) == pytest.approx((1.3, 0.7, 0.2, 0.2), rel=1e-13)
    assert lh_to_be(LHParams(L=0.1, kappa=0.2, kappa_bar=0.2)) == BEParams(L=0.1, a=0.0, b=-27.0, c=13.5)


def test_be_to_lh_requires_critical_point_at_two_thirds():
    with pytest.raises(ParameterError, match="3a \\+ b \\+ 2c"):
        be_to_lh(BEParams(a=0.0, b=-27.0, c=13.6))
    with pytest.raises(ParameterError, match="consistency"):
        lh_to_be(LHParams(L=0.1, kappa=0.2, kappa_bar=0.2, H0=-1.77))


def test_dw_regime_rejects_just_outside_and_accepts_just_inside():
    """eq. DW_parameter_regime: 6ϖ + 8â/81 > κκ̄/(2κ−κ̄) ΔH0²; the sharp bound behind eq. k3_ival (I6)."""
    kappa, kb, varpi, a_hat = 0.2, 0.2, 1.0, 0.0
    crit = math.sqrt((6 * varpi + 8 * a_hat / 81) * (2 * kappa - kb) / (kappa * kb))  # |ΔH0| at the bound
    inside = LHParams(kappa=kappa, kappa_bar=kb, H0=-crit * (1 - 1e-6), varpi=varpi, a_hat=a_hat)
    outside = LHParams(kappa=kappa, kappa_bar=kb, H0=-crit * (1 + 1e-6), varpi=varpi, a_hat=a_hat)
    check_lh(inside)
    with pytest.raises(ParameterError, match="DW_parameter_regime"):
        check_lh(outside)
    # I6: the two bounds coincide: (9/4) C (2 l0 − l0_bar) − k3² ∝ (8â + 486ϖ)(2κ − κ̄) − 81κκ̄ΔH0²
    c = lh_to_ldg(outside)
    assert 2.25 * c["C"] * (2 * c["l0"] - c["l0_bar"]) - c["k3"] ** 2 < 0
    c = lh_to_ldg(inside)
    assert 2.25 * c["C"] * (2 * c["l0"] - c["l0_bar"]) - c["k3"] ** 2 > 0


def test_paper_parameters_are_admissible_and_domains_enforced():
    check_lh(LHParams(L=0.1, kappa=0.2, kappa_bar=0.2, H0=-1.77, H0_hat=0.0, varpi=1.0, a_hat=0.0))
    check_be(BEParams(L=0.1, a=0.0, b=-27.0, c=13.5))
    for bad, what in [(dict(kappa_bar=0.3), "kappa_bar"), (dict(kappa_bar=-0.01), "kappa_bar"),
                      (dict(L=-0.1), "L >= 0"), (dict(kappa=-1.0, kappa_bar=-1.0), "kappa"),
                      (dict(M=-1.0), "M >= 0"), (dict(varpi=-0.01), "DW_parameter_regime")]:
        with pytest.raises(ParameterError, match=what):
            check_lh(LHParams(**{**dict(L=0.1, kappa=0.2, kappa_bar=0.2), **bad}))
    with pytest.raises(ParameterError, match="c > 0"):
        check_be(BEParams(c=-0.001))


def test_lh_with_zero_bending_modulus_is_refused_with_the_reason():
    """κ = 0 (so κ̄ = 0) empties eq. k3_ival's open interval unless C = 0; the message says so (it used to read
    '|-0| < 0 is false')."""
    with pytest.raises(ParameterError, match="kappa = 0 leaves eq. k3_ival"):
        check_lh(LHParams(L=0.1, kappa=0.0, kappa_bar=0.0, H0=-1.0, varpi=1.0))
    check_lh(LHParams(L=0.1, kappa=0.0, kappa_bar=0.0, H0=0.0, H0_hat=0.0, varpi=0.0, a_hat=0.0))  # C = 0


def test_params_docstrings_list_every_declared_parameter():
    """The Parameters section of each Params class is generated from its param() declarations."""
    from lipidflow.models import NSHParams
    from lipidflow.models.base import param_specs

    for cls in (NSHParams, BEParams, LHParams):
        doc = cls.__doc__
        assert doc.index("Parameters\n----------") < doc.index("Notes\n-----")
        for s in param_specs(cls):
            assert f"{s.name} : " in doc and s.doc in doc, (cls.__name__, s.name)
