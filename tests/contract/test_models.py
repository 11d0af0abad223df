"""Contract tests over the model registry, and "adding a model is one file": two models defined each in one new
module (tests/contract/plugins: NSH with its own viscous stress, NSH with an extra scalar field), run by name through
``lipidflow run`` / ``lipidflow check`` with their parameters validated from their own Params — no edit elsewhere.

Every registered model (built-ins and the two plugins) must: round-trip its config, have a non-increasing total
energy on a short run, and resume bit for bit from a checkpoint."""
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import lipidflow
from lipidflow.cli import app
from lipidflow.config import dump_config, parse_config
from lipidflow.models import PLUGIN_ENV, registry
from lipidflow.models.registry import PluginError

PLUGINS = Path(__file__).parent / "plugins"
PLUGIN_MODULES = ("lf_nsh_newtonian", "lf_nsh_dye")
sys.path.insert(0, str(PLUGINS))
for _m in PLUGIN_MODULES:  # registers them for the parametrisation below (as LIPIDFLOW_MODELS does for the CLI)
    importlib.import_module(_m)
MODEL_NAMES = sorted(registry())

CASE = """
[surface]
shape = "sphere"
maxh = 0.45
perturbation = [ {{ l = 3, m = 2, amplitude = {amplitude} }} ]
[model]
name = "{model}"
{extra}
[time]
scheme = "euler"    # the paper's scheme: its discrete energy inequality is what the energy test asserts
adaptive = false
dt = 1e-2
t_end = {t_end}
[mesh]
motion = "bgn"
[output]
vtk_every = 3
checkpoint_every = 2
plot = false
"""


def _case(tmp_path, model, t_end=0.06, extra="", amplitude=0.2):
    p = tmp_path / f"{model}_{abs(hash(extra)) % 10**8}_{t_end:g}_{amplitude:g}.toml"
    p.write_text(CASE.format(model=model, t_end=t_end, extra=extra, amplitude=amplitude))
    return p


def _env():
    return {**os.environ, PLUGIN_ENV: ",".join(PLUGIN_MODULES),
            "PYTHONPATH": os.pathsep.join([str(PLUGINS), os.environ.get("PYTHONPATH", "")])}


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "lipidflow", *map(str, args)], capture_output=True, text=True,
                          timeout=600, env=_env())


def test_registry_has_the_builtins_and_the_plugins():
    assert {"nsh", "be", "lh", "nsh_newtonian", "nsh_dye"} <= set(MODEL_NAMES)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_config_round_trip(name, tmp_path):
    """Defaults from the model's Params; dump → parse gives the same config; unknown keys are refused."""
    import tomllib

    cfg = lipidflow.load_config(_case(tmp_path, name))
    cls = registry()[name]
    assert cfg.model.params() == cls.Params()  # every default comes from the one declaration
    again = parse_config(tomllib.loads(dump_config(cfg)))
    assert again.model_dump(exclude={"meta"}) == cfg.model_dump(exclude={"meta"})
    assert type(again.model) is type(cfg.model)
    with pytest.raises(lipidflow.ConfigError, match="override 'model.not_a_parameter': unknown key"):
        lipidflow.load_config(_case(tmp_path, name), overrides={"model.not_a_parameter": 1.0})


def _energy_run(name, tmp_path, t_end=0.05):
    cfg = lipidflow.load_config(_case(tmp_path, name, t_end))
    return lipidflow.run(cfg, out=tmp_path / "run")


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_energy_non_increasing_on_a_short_run(name, tmp_path):
    e = _energy_run(name, tmp_path).energy
    E = e["E_total"].to_numpy()
    assert len(E) == 6 and np.all(np.diff(E) <= 1e-10 * abs(E[0])), np.diff(E)
    assert (e["dissipation"].iloc[1:] > 0).all()


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_restart_is_bitwise_identical(name, tmp_path):
    ref, part = tmp_path / "ref", tmp_path / "part"
    cfg = lipidflow.load_config(_case(tmp_path, name))
    lipidflow.run(cfg, out=ref)
    lipidflow.run(lipidflow.load_config(_case(tmp_path, name), overrides={"time.max_steps": 3}), out=part)
    assert lipidflow.open_run(part).summary["status"] == "finished"
    lipidflow.run(cfg, out=part, resume=True)
    assert (part / "energy.csv").read_bytes() == (ref / "energy.csv").read_bytes()
    assert (part / "paraview" / "fields.pvd").read_text() == (ref / "paraview" / "fields.pvd").read_text()


# ---------------------------------------------------------------------------------------------- the plugins
def test_plugin_runs_through_the_cli_and_its_params_are_validated(tmp_path):
    case = _case(tmp_path, "nsh_newtonian", extra="eta_s = 2.0")
    res = _cli("check", case)
    assert res.returncode == 0 and "model nsh_newtonian" in res.stdout, res.stderr
    bad = _case(tmp_path, "nsh_newtonian", extra="eta_s = -1.0")
    res = _cli("check", bad)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "model.eta_s" in lines[0] and "greater than 0" in lines[0]
    res = _cli("run", bad, "--out", tmp_path / "bad")
    assert res.returncode == 2 and not (tmp_path / "bad").exists()  # nothing written
    res = _cli("run", case, "--out", tmp_path / "out", "--quiet")
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["model"] == "nsh_newtonian"
    assert "eta_s" in _cli("list-models").stdout


def test_newtonian_plugin_at_eta_s_equal_upsilon_is_nsh_bit_for_bit(tmp_path):
    """A limit that must coincide: σ = η_s E(V) with η_s = υ(1 + ξ/3)² = 1 is the NSH viscous stress."""
    a = lipidflow.run(lipidflow.load_config(_case(tmp_path, "nsh_newtonian", extra="eta_s = 1.0")), out=tmp_path / "a")
    b = lipidflow.run(lipidflow.load_config(_case(tmp_path, "nsh")), out=tmp_path / "b")
    c = lipidflow.run(lipidflow.load_config(_case(tmp_path, "nsh_newtonian", extra="eta_s = 3.0")), out=tmp_path / "c")
    assert (a.path / "energy.csv").read_bytes() == (b.path / "energy.csv").read_bytes()
    # three times the viscosity: slower relaxation of the bending energy
    assert c.energy["U_H"].iloc[-1] > b.energy["U_H"].iloc[-1]


def test_extra_field_is_stepped_written_and_checkpointed(tmp_path):
    """The dye c: picked up by the stepper (sub-step), energy.csv (c_min/mean/max), ParaView, checkpoint and
    summary. On the unit sphere (at rest) c⁰ = c0 + c1 z is an l = 1 eigenfunction of Δ_C (eigenvalue −2): backward
    Euler damps its amplitude by (1 + 2Dτ)⁻ⁿ exactly in time, ∫c is conserved."""
    D, tau, n = 0.5, 1e-2, 10
    res = _cli("run", _case(tmp_path, "nsh_dye", t_end=n * tau, extra=f"D = {D}", amplitude=0.0),
               "--out", tmp_path / "dye", "--quiet")
    assert res.returncode == 0, res.stderr
    run = lipidflow.open_run(tmp_path / "dye")
    e = run.energy
    assert {"c_min", "c_mean", "c_max"} <= set(e.columns) and "c_mean" in run.summary
    assert abs(e["c_mean"].iloc[-1] / e["c_mean"].iloc[0] - 1) < 1e-6
    spread = (e["c_max"] - e["c_min"]).to_numpy()
    assert spread[0] == pytest.approx(2 * 0.5, rel=1e-2)
    assert spread[-1] / spread[0] == pytest.approx((1 + 2 * D * tau) ** -n, rel=2e-3)  # 0.9053; no diffusion: 1
    vtu = sorted((tmp_path / "dye" / "paraview").glob("fields_*.vtu"))[-1].read_text(errors="replace")
    assert 'Name="c"' in vtu
    from lipidflow.io.checkpoint import load_checkpoint

    arrays, _ = load_checkpoint(tmp_path / "dye")
    assert "c" in arrays


def test_cross_parameter_check_of_a_plugin_is_a_config_error(tmp_path):
    res = _cli("check", _case(tmp_path, "nsh_dye", extra="c0 = 0.5\nc1 = 0.5"))
    assert res.returncode == 2 and "c0 >= 2|c1| violated" in res.stderr


def test_a_plugin_that_cannot_be_imported_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setenv(PLUGIN_ENV, "no_such_module_xyz")
    with pytest.raises(PluginError, match="no_such_module_xyz"):
        registry()
    res = CliRunner().invoke(app, ["check", str(_case(tmp_path, "nsh"))])
    assert res.exit_code == 2 and "cannot import model module 'no_such_module_xyz'" in res.output
