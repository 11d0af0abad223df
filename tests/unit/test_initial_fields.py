"""Initial values of a model's field: the ``[initial] <field>`` schema (float or table; β of BE and LH in the
config tests), the range a field declares, and the CoefficientFunction."""
from __future__ import annotations

import math
import tomllib

import ngsolve as ngs
import numpy as np
import pytest
import tomli_w
from pydantic import ValidationError

import lipidflow
from lipidflow.config import _format, _Strict, initial_config_class, parse_config
from lipidflow.diagnostics.energies import field_range
from lipidflow.discretization.spaces import scalar_p2, vector_p2
from lipidflow.geometry.initial_fields import (InitialPatch, InitialTable, InitialValue, initial_field_cf,
                                              initial_value_range, surface_centroid)
from lipidflow.models.base import BETA_RANGE, TWO_THIRDS
from lipidflow.geometry.surfaces import sphere

Y10_MAX = math.sqrt(3.0 / (4.0 * math.pi))


class _Initial(_Strict):
    beta: InitialValue = 2.0 / 3.0


def _error(beta) -> str:
    with pytest.raises(ValidationError) as exc:
        _Initial.model_validate({"beta": beta})
    return _format(exc.value, "config", "initial")


def _patch(**kw):
    return {"direction": [0.0, 0.0, 1.0], "radius_deg": 30.0, "value": 1.0, "width_deg": 5.0, **kw}


# --- schema ---------------------------------------------------------------------------------------------------
def test_float_int_and_default():
    assert _Initial().beta == pytest.approx(2 / 3)
    assert _Initial.model_validate({"beta": 0.5}).beta == 0.5
    one = _Initial.model_validate({"beta": 1}).beta   # a TOML integer is a float
    assert isinstance(one, float) and one == 1.0


def test_table_from_toml_and_round_trip():
    text = """
    [initial.beta]
    mean = 0.6
    perturbation = [{ l = 2, m = -1, amplitude = 0.05 }]
    noise = 0.01
    seed = 7
    [initial.beta.patch]
    direction = [0, 0, 2]
    radius_deg = 30
    value = 0.9
    width_deg = 5
    """
    cfg = _Initial.model_validate(tomllib.loads(text)["initial"])
    b = cfg.beta
    assert isinstance(b, InitialTable) and b.mean == 0.6 and b.seed == 7
    assert b.perturbation[0].m == -1 and b.patch.radius_deg == 30.0 and b.all_patches() == [b.patch]
    dumped = tomllib.loads(tomli_w.dumps(cfg.model_dump(exclude_none=True)))
    assert _Initial.model_validate(dumped) == cfg
    assert _Initial.model_validate({"beta": b}).beta is b
    assert _Initial.model_validate({"beta": {}}).beta == InitialTable()


@pytest.mark.parametrize("beta, message", [
    ({"patch": _patch(radius_deg=200)}, "initial.beta.patch.radius_deg: must be in (0, 180) (got 200)"),
    ({"patch": _patch(radius_deg=0)}, "initial.beta.patch.radius_deg: must be in (0, 180) (got 0)"),
    ({"patches": [_patch(radius_deg=180.0)]}, "initial.beta.patches.0.radius_deg: must be in (0, 180) (got 180.0)"),
    ({"patch": _patch(width_deg=0.0)}, "initial.beta.patch.width_deg: must be in (0, 180) (got 0.0)"),
    ({"patch": _patch(direction=[0, 0, 0])}, "initial.beta.patch.direction: must be a non-zero vector [x, y, z]"),
    ({"patch": _patch(direction=[0, 1])}, "initial.beta.patch.direction: must be a non-zero vector [x, y, z]"),
    ({"noise": -0.1}, "initial.beta.noise: must be >= 0 (got -0.1)"),
    ({"seed": -1}, "initial.beta.seed: must be >= 0 (got -1)"),
    ({"seed": 1.5}, "initial.beta.seed: Input should be a valid integer"),
    ({"colour": 1}, "unknown key 'initial.beta.colour'"),
    ({"patch": {**_patch(), "sharpness": 2}}, "unknown key 'initial.beta.patch.sharpness'"),
    ({"perturbation": [{"l": 1, "m": 2, "amplitude": 0.1}]}, "initial.beta.perturbation.0: |m| must be <= l"),
    ({"perturbation": [{"l": 61, "m": 0, "amplitude": 0.1}]}, "initial.beta.perturbation.0.l: must be in [0, 60]"),
    ({"mean": float("nan")}, "initial.beta.mean: Input should be a finite number"),
    (True, "initial.beta: must be a number (uniform) or a table"),
    ("high", "initial.beta: must be a number (uniform) or a table"),
])
def test_rejected(beta, message):
    err = _error(beta)
    assert message in err and "\n" not in err


def test_patch_model_direct():
    with pytest.raises(ValidationError):
        InitialPatch(direction=[0.0, 0.0, 0.0], radius_deg=10.0, value=1.0, width_deg=1.0)


def test_value_range_encloses_the_table():
    assert initial_value_range(0.25, TWO_THIRDS) == (0.25, 0.25)
    a = 0.1
    lo, hi = initial_value_range(InitialTable(perturbation=[{"l": 1, "m": 0, "amplitude": a}]), 0.5)
    assert lo == pytest.approx(0.5 - a * Y10_MAX, abs=1e-4 * a) and hi == pytest.approx(0.5 + a * Y10_MAX, abs=1e-4 * a)
    table = InitialTable(mean=0.1, patches=[_patch(value=0.6), _patch(value=-0.2)], noise=0.05)
    assert initial_value_range(table, TWO_THIRDS) == pytest.approx((-0.25, 0.65))


# --- [initial] of a model: its fields' keys and declared ranges --------------------------------------------------
def _config_error(model: str, initial) -> str:
    with pytest.raises(lipidflow.ConfigError) as exc:
        parse_config({"model": {"name": model}, "initial": initial})
    assert "\n" not in str(exc.value)
    return str(exc.value)


def test_initial_keys_are_the_fields_of_the_model():
    assert set(initial_config_class("be").model_fields) == {"velocity", "angular_velocity", "beta"}
    assert set(initial_config_class("nsh").model_fields) == {"velocity", "angular_velocity"}
    cfg = parse_config({"model": {"name": "lh"}})
    assert cfg.initial.beta is None and cfg.initial.field_values() == {}      # unset: the model's β⁰ = 2/3
    cfg = parse_config({"model": {"name": "lh"}, "initial": {"beta": 0.6829}})  # the LH equilibrium (BETA_RANGE)
    assert cfg.initial.field_values() == {"beta": 0.6829}
    for initial in ({"beta": 0.5}, {"beta": {"mean": 0.5}}):
        assert _config_error("nsh", initial) == ("config: initial.beta: model 'nsh' has no field 'beta' ([initial] "
                                                 "takes velocity, angular_velocity)")


@pytest.mark.parametrize("model", ["be", "lh"])
@pytest.mark.parametrize("beta, got", [
    (2.0, "got 2"), (-1.0, "got -1"), ({"mean": 2.0}, "the table's values reach [2, 2]"),
    ({"mean": -1.0}, "the table's values reach [-1, -1]"), ({"noise": 2.0}, "the table's values reach [-1.333, 2.667]"),
    ({"mean": 0.0, "patch": _patch(value=0.9)}, "the table's values reach [0, 0.9]"),
])
def test_initial_beta_outside_the_q_tensor_range_is_refused(model, beta, got):
    lo, hi = BETA_RANGE
    assert (lo, hi) == pytest.approx((-0.4, 0.7333), abs=1e-4)    # [−1/3, 2/3] widened by 10 % of 2/3
    assert _config_error(model, {"beta": beta}) == (f"config: initial.beta: must be in [-0.4, 0.7333], the range "
                                                    f"model '{model}' declares for beta ({got})")


# --- the CoefficientFunction -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def surf():
    return sphere(1.0, maxh=0.2)


def _p2(surface, cf):
    gf = ngs.GridFunction(scalar_p2(surface.mesh))
    gf.Set(cf, definedon=surface.mesh.Boundaries(".*"))
    return gf


def _mean(surface, cf):
    return float(surface.integrate(cf)) / surface.area()


def test_float_spec_is_a_float(surf):
    assert initial_field_cf(0.5, surf) == 0.5


def test_mean_only_is_constant(surf):
    lo, hi = field_range(surf, _p2(surf, initial_field_cf(InitialTable(mean=0.3), surf)))
    assert lo == pytest.approx(0.3, abs=1e-12) and hi == pytest.approx(0.3, abs=1e-12)


def test_harmonic_l1(surf):
    a = 0.1
    gf = _p2(surf, initial_field_cf(InitialTable(perturbation=[{"l": 1, "m": 0, "amplitude": a}]), surf, TWO_THIRDS))
    assert _mean(surf, gf) == pytest.approx(2 / 3, abs=1e-6)            # Y_10 has zero mean
    lo, hi = field_range(surf, gf)
    assert hi == pytest.approx(2 / 3 + a * Y10_MAX, abs=1e-3 * a)
    assert lo == pytest.approx(2 / 3 - a * Y10_MAX, abs=1e-3 * a)


def test_hemisphere_patch(surf):
    spec = InitialTable(mean=0.2, patch=_patch(direction=[0, 0, 3], radius_deg=90.0, width_deg=2.0))
    cf = initial_field_cf(spec, surf)
    assert _mean(surf, cf) == pytest.approx(0.6, abs=1e-3)              # (value + bg)/2 = (1 + 0.2)/2
    assert _mean(surf, _p2(surf, cf)) == pytest.approx(0.6, abs=5e-3)
    assert float(surf.integrate(cf * ngs.IfPos(ngs.z - 0.5, 1.0, 0.0))) / \
        float(surf.integrate(ngs.IfPos(ngs.z - 0.5, 1.0, 0.0))) == pytest.approx(1.0, abs=1e-6)   # value inside


def test_later_patch_overrides(surf):
    spec = InitialTable(mean=0.2, patch=_patch(radius_deg=90.0, value=1.0),
                     patches=[_patch(radius_deg=90.0, value=0.2)])
    assert [p.value for p in spec.all_patches()] == [1.0, 0.2]
    cap = ngs.IfPos(ngs.z - 0.5, 1.0, 0.0)    # well inside both caps (θ < 60°): the later patch's value
    cf = initial_field_cf(spec, surf)
    assert float(surf.integrate(cf * cap)) / float(surf.integrate(cap)) == pytest.approx(0.2, abs=1e-5)


def test_noise_reproducible_bounded_and_seeded(surf):
    def values(seed, noise=0.05):
        gf = _p2(surf, initial_field_cf(InitialTable(mean=0.5, noise=noise, seed=seed), surf))
        ir = ngs.IntegrationRule([(0, 0), (1, 0), (0, 1), (0.5, 0), (0.5, 0.5), (0, 0.5), (1 / 3, 1 / 3)], [0] * 7)
        return np.asarray(gf(surf.mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND))).ravel()

    a, b, c = values(3), values(3), values(4)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - 0.5)) <= 0.05 + 1e-12 and np.max(np.abs(a - 0.5)) > 0.04
    assert np.max(np.abs(a - c)) > 0.01


def test_centroid_follows_the_surface():
    s = sphere(1.0, maxh=0.3)
    shift = ngs.GridFunction(vector_p2(s.mesh))
    shift.Set(ngs.CF((0.5, -0.25, 2.0)), definedon=s.mesh.Boundaries(".*"))
    s.move(shift.vec)
    assert surface_centroid(s) == pytest.approx((0.5, -0.25, 2.0), abs=1e-6)
    a = 0.1
    gf = _p2(s, initial_field_cf(InitialTable(perturbation=[{"l": 1, "m": 0, "amplitude": a}]), s, TWO_THIRDS))
    assert _mean(s, gf) == pytest.approx(2 / 3, abs=1e-6)
    assert field_range(s, gf)[1] == pytest.approx(2 / 3 + a * Y10_MAX, abs=2e-3 * a)
    gf0 = _p2(s, initial_field_cf(InitialTable(perturbation=[{"l": 1, "m": 0, "amplitude": a}]), s, TWO_THIRDS,
                                  centroid=(0, 0, 0)))
    assert field_range(s, gf0)[0] > 2 / 3 + 0.5 * a * Y10_MAX   # x̂ about the origin: all in the upper half
