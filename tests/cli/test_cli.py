"""CLI: outputs of a run, bad input (one line, exit 2, nothing written), --force, failure (exit 3)."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lipidflow.cli import app

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

TINY = """
[surface]
shape = "sphere"
maxh = 0.4
perturbation = [ { l = 5, m = 3, amplitude = 0.3 } ]
[model]
name = "nsh"
[time]
dt = 1e-2
t_end = 0.05
[output]
vtk_every = 2
"""

REQUIRED_COLUMNS = "step,t,dt,U_H,E_pot,E_kin,E_total,dissipation,area,volume,min_angle_deg,max_speed".split(",")


@pytest.fixture
def case(tmp_path):
    p = tmp_path / "case.toml"
    p.write_text(TINY)
    return p


def test_run_writes_all_outputs(case, tmp_path):
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--set", "time.t_end=0.04"])
    assert res.exit_code == 0, res.output
    for f in ("config.toml", "energy.csv", "energy.png", "summary.json", "paraview/fields.pvd"):
        assert (out / f).is_file(), f
    rows = list(csv.DictReader(open(out / "energy.csv")))
    assert set(REQUIRED_COLUMNS) <= set(rows[0])
    assert len(rows) == 5 and float(rows[-1]["t"]) == pytest.approx(0.04)
    s = json.loads((out / "summary.json").read_text())
    for k in ("status", "t", "steps", "wall_time_s", "ndofs", "U_H", "area", "volume", "radius_equivalent"):
        assert k in s
    assert s["status"] == "finished" and s["steps"] == 4
    assert "t_end = 0.04" in (out / "config.toml").read_text()  # the resolved config, with overrides
    assert "lipidflow_version" in (out / "config.toml").read_text()
    assert len(list((out / "paraview").glob("*.vtu"))) == 3  # steps 0, 2, 4
    # the resolved config is itself a valid config
    assert runner.invoke(app, ["check", str(out / "config.toml")]).exit_code == 0


def test_existing_output_needs_force(case, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--set", "time.t_end=0.01"])
    assert res.exit_code == 2 and "--force" in res.output
    assert (out / "keep.txt").read_text() == "precious"
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--set", "time.t_end=0.01", "--force"])
    assert res.exit_code == 0 and not (out / "keep.txt").exists()


BAD = [
    ("unknown key", "[time]\ndtt = 1.0\n", [], "time.dtt"),
    ("wrong type", "[model]\nkappa = 'soft'\n", [], "model.kappa"),
    ("negative viscosity", "[model]\nupsilon = -1.0\n", [], "model.upsilon"),
    ("dt <= 0", "[time]\ndt = 0.0\n", [], "time.dt"),
    ("t_end < 0", "[time]\nt_end = -1.0\n", [], "time.t_end"),
    ("maxh <= 0", "[surface]\nmaxh = 0.0\n", [], "surface.maxh"),
    ("|m| > l", "[surface]\nperturbation = [ { l = 2, m = 3, amplitude = 0.1 } ]\n", [], "surface.perturbation"),
    ("unknown model", "[model]\nname = 'nope'\n", [], "model.name"),
    ("unknown shape", "[surface]\nshape = 'torus'\n", [], "surface.shape"),
    ("ellipsoid without axes", "[surface]\nshape = 'ellipsoid'\n", [], "axes"),
    ("bad immobility", "[model]\nimmobility = 'sticky'\n", [], "model.immobility"),
    ("missing mesh file", "[surface]\nshape = 'file'\npath = 'nowhere.stl'\n", [], "nowhere.stl"),
    ("not TOML", "[surface\n", [], "TOML"),
    ("--set unknown key", "", ["--set", "time.foo=1"], "time.foo"),
    ("--set bad value", "", ["--set", "time.dt=-1"], "time.dt"),
    ("--set without =", "", ["--set", "time.dt"], "KEY=VALUE"),
    ("nan", "[model]\nkappa = nan\n", [], "model.kappa"),
    ("kappa_bar > kappa", "[model]\nname = 'lh'\nkappa = 0.2\nkappa_bar = 0.3\n", [], "kappa_bar <= kappa"),
    ("outside DW regime", "[model]\nname = 'lh'\nH0 = -20.0\nvarpi = 0.01\n", [], "DW_parameter_regime"),
    ("BE unbounded", "[model]\nname = 'be'\nc = -1.0\n", [], "c > 0"),
    ("LH key on BE", "[model]\nname = 'be'\nkappa = 0.2\n", [], "model.kappa"),
    ("beta iterations 0", "[solver]\nbeta_iterations = 0\n", [], "solver.beta_iterations"),
    ("unknown strategy", "[solver]\nstrategy = 'lu'\n", [], "solver.strategy"),
    ("residual tol 0", "", ["--set", "solver.residual_tol=0"], "solver.residual_tol"),
    ("krylov tol too loose", "", ["--set", "solver.krylov_tol=0.5"], "solver.krylov_tol"),
    ("max iterations 1", "", ["--set", "solver.max_iterations=1"], "solver.max_iterations"),
    ("unknown volume mode", "[constraints]\nvolume = 'fixed'\n", [], "constraints.volume"),
    ("reduced volume 0", "[constraints]\nvolume = 'conserve'\nreduced_volume = 0.0\ndeflation_time = 1.0\n", [],
     "constraints.reduced_volume"),
    ("reduced volume > 1", "[constraints]\nvolume = 'conserve'\nreduced_volume = 1.2\ndeflation_time = 1.0\n", [],
     "constraints.reduced_volume"),
    ("negative deflation time", "[constraints]\nvolume = 'conserve'\nreduced_volume = 0.8\ndeflation_time = -1.0\n",
     [], "constraints.deflation_time"),
    ("deflation without its time", "[constraints]\nvolume = 'conserve'\nreduced_volume = 0.8\n", [], "deflation_time"),
    ("deflation of a free volume", "[constraints]\nreduced_volume = 0.8\ndeflation_time = 1.0\n", [],
     "volume = 'conserve'"),
    ("deflating a sphere", "[constraints]\nvolume = 'conserve'\nreduced_volume = 0.8\ndeflation_time = 1.0\n", [],
     "sphere (v = 1)"),
    ("ellipsoid v > 1", "[surface]\nshape = 'ellipsoid'\nreduced_volume = 1.5\nkind = 'prolate'\n", [],
     "surface.reduced_volume"),
    ("ellipsoid without kind", "[surface]\nshape = 'ellipsoid'\nreduced_volume = 0.8\n", [], "kind"),
    ("ellipsoid axes and v", "[surface]\nshape = 'ellipsoid'\naxes = [1.0, 1.0, 2.0]\nreduced_volume = 0.8\n"
     "kind = 'prolate'\n", [], "either axes"),
    ("patch outside the surface", "[model]\nname = 'be'\n[initial.beta]\npatch = { direction = [0.0, 0.0, 1.0], "
     "radius_deg = 200.0, value = 0.5, width_deg = 5.0 }\n", [], "initial.beta.patch.radius_deg"),
    ("patch without direction", "[model]\nname = 'lh'\n[initial.beta]\npatch = { direction = [0.0, 0.0, 0.0], "
     "radius_deg = 30.0, value = 0.5, width_deg = 5.0 }\n", [], "initial.beta.patch.direction"),
    ("negative noise", "[model]\nname = 'be'\n[initial.beta]\nnoise = -0.1\n", [], "initial.beta.noise"),
    ("beta not a number", "[model]\nname = 'be'\n[initial]\nbeta = 'high'\n", [], "initial.beta"),
    # β = 2S/3 of the Q-tensor ansatz: S in [-1/2, 1], with a 10 % margin of 2/3 (models/base.py BETA_RANGE)
    ("beta mean 2", "[model]\nname = 'be'\n[initial.beta]\nmean = 2.0\n", [],
     "initial.beta: must be in [-0.4, 0.7333]"),
    ("beta mean -1", "[model]\nname = 'lh'\n[initial.beta]\nmean = -1.0\n", [],
     "initial.beta: must be in [-0.4, 0.7333]"),
    ("beta noise 2", "[model]\nname = 'lh'\n[initial.beta]\nnoise = 2.0\n", [],
     "initial.beta: must be in [-0.4, 0.7333]"),
    ("uniform beta 2 by --set", "[model]\nname = 'be'\n", ["--set", "initial.beta=2"],
     "initial.beta: must be in [-0.4, 0.7333]"),
    ("beta for NSH", "[initial]\nbeta = 0.5\n", [], "initial.beta: model 'nsh' has no field 'beta'"),
    ("beta table for NSH", "[initial.beta]\nmean = 0.5\n", [], "initial.beta: model 'nsh' has no field 'beta'"),
    ("--set beta for NSH", "", ["--set", "initial.beta=0.5"], "model 'nsh' has no field 'beta'"),
    ("perturbation folds the sphere", "[surface]\nperturbation = [ { l = 5, m = 3, amplitude = 5.0 } ]\n", [],
     "surface would fold"),
    ("perturbation folds the ellipsoid", "[surface]\nshape = 'ellipsoid'\naxes = [1.0, 1.0, 0.3]\n"
     "perturbation = [ { l = 2, m = 0, amplitude = -0.6 } ]\n", [], "surface would fold"),
    ("maxh beyond the memory", "[surface]\nmaxh = 0.002\n", [], "GB"),
    ("negative tangential relaxation", "[mesh]\ntangential_relaxation = -1.0\n", [], "mesh.tangential_relaxation"),
    ("tangential relaxation with bgn", "[mesh]\nmotion = 'bgn'\ntangential_relaxation = 0.01\n", [],
     "tangential_relaxation applies to motion = \"area\" only"),
]


@pytest.mark.parametrize("what,text,extra,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, what, text, extra, needle):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    out = tmp_path / "out"
    for cmd in (["run", str(p), "--out", str(out), *extra], ["check", str(p), *extra]):
        res = runner.invoke(app, cmd)
        assert res.exit_code == 2, (what, res.output)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and needle in lines[0], (what, res.stderr)
        assert not out.exists()


def test_check_prints_ok_with_the_size_estimate(case):
    res = runner.invoke(app, ["check", str(case)])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1 and ": ok (model nsh" in lines[0], res.stdout
    assert "surface.maxh = 0.4: about" in lines[0] and "DOFs" in lines[0] and "this machine has" in lines[0]


def test_memory_refusal_is_a_check_of_the_machine_not_of_the_schema(case, tmp_path, monkeypatch):
    """The schema accepts a maxh whatever the machine; check_config (``lipidflow check``, and ``lipidflow run``
    before writing anything) refuses it on a machine too small, with the numbers, in one line."""
    import lipidflow
    from lipidflow import api

    cfg = lipidflow.load_config(case)                                   # valid on any machine
    assert lipidflow.parse_config({"surface": {"maxh": 0.002}}).surface.maxh == 0.002
    assert "DOFs" in api.check_config(cfg)[0]
    monkeypatch.setattr(api, "machine_memory", lambda: 2.0**20)         # a 1 MB machine
    with pytest.raises(lipidflow.ConfigError, match=r"surface.maxh = 0.4: about .* DOFs, needing about .* GB; "
                                                     r"this machine has 0.000977 GB \(use a larger maxh\)"):
        api.check_config(cfg)
    out = tmp_path / "out"
    for cmd in (["check", str(case)], ["run", str(case), "--out", str(out)]):
        res = runner.invoke(app, cmd)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and "surface.maxh = 0.4" in lines[0], res.stderr
        assert not out.exists()
    with pytest.raises(lipidflow.ConfigError, match="use a larger maxh"):
        lipidflow.run(cfg, out=out)
    assert not out.exists()


def test_missing_config_file(tmp_path):
    res = runner.invoke(app, ["check", str(tmp_path / "none.toml")])
    assert res.exit_code == 2 and "none.toml" in res.stderr


def test_bad_mesh_file_is_input_error(tmp_path):
    (tmp_path / "open.stl").write_text("solid x\nendsolid x\n")
    p = tmp_path / "c.toml"
    p.write_text("[surface]\nshape = 'file'\npath = 'open.stl'\n")
    res = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "open.stl" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_numerical_failure_exit_3_keeps_outputs(case, tmp_path, monkeypatch):
    from lipidflow.timestepping import ale

    real_step = ale.ALEStepper.step

    def failing_step(self):
        if self.step_count == 2:
            raise ale.SolveError("factorisation failed: injected")
        return real_step(self)

    monkeypatch.setattr(ale.ALEStepper, "step", failing_step)
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(case), "--out", str(out)])
    assert res.exit_code == 3
    assert "step 3" in res.stderr and "injected" in res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["steps"] == 2 and "injected" in s["message"]
    assert len(list(csv.DictReader(open(out / "energy.csv")))) == 3  # steps 0, 1, 2 kept


def test_installed_entry_point():
    exe = Path(sys.executable).parent / "lipidflow"
    res = subprocess.run([str(exe), "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "run" in res.stdout


@pytest.mark.parametrize("name", ["be", "lh"])
def test_order_parameter_run_writes_beta(tmp_path, name):
    p = tmp_path / "c.toml"
    p.write_text(TINY.replace('name = "nsh"', f'name = "{name}"'))
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(p), "--out", str(out), "--set", "time.t_end=0.02"])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(open(out / "energy.csv")))
    for col in ("beta_min", "beta_mean", "beta_max", "E_elastic", "E_bending", "E_gaussian"):
        assert col in rows[0]
    assert float(rows[-1]["beta_min"]) < 2 / 3  # β moved off 2/3 on the perturbed sphere
    assert 'Name="beta"' in (out / "paraview" / "fields_0000000.vtu").read_text(errors="ignore")
    s = json.loads((out / "summary.json").read_text())
    assert {"beta_min", "beta_mean", "beta_max"} <= set(s)


def _write_mesh(path, points, cells):
    import meshio

    meshio.write(str(path), meshio.Mesh(points, cells))


def _octahedron():
    import numpy as np

    P = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    T = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return P, T


def _bad_mesh_files(tmp_path):
    import numpy as np

    P, T = _octahedron()
    files = {}
    (tmp_path / "garbage.stl").write_bytes(b"\x00\x01 not a mesh at all \xff" * 10)
    files["unreadable"] = ("garbage.stl", "garbage.stl")
    _write_mesh(tmp_path / "open.obj", P, [("triangle", T[:-1])])
    files["not closed"] = ("open.obj", "not closed")
    fin = np.vstack([P, [[1, 1, 1]]])
    _write_mesh(tmp_path / "fin.obj", fin, [("triangle", np.vstack([T, [[0, 2, 6]]]))])
    files["not manifold"] = ("fin.obj", "not manifold")
    # minimal real projective plane: 6 vertices, 10 triangles (non-orientable, closed, manifold)
    rp2 = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 5, 1],
                    [1, 2, 4], [2, 3, 5], [3, 4, 1], [4, 5, 2], [5, 1, 3]])
    rng = np.random.default_rng(0)
    _write_mesh(tmp_path / "rp2.obj", rng.normal(size=(6, 3)), [("triangle", rp2)])
    files["not orientable"] = ("rp2.obj", "not orientable")
    cube = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    quads = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
    _write_mesh(tmp_path / "cube.vtu", cube, [("quad", quads)])
    files["not triangles"] = ("cube.vtu", "only triangles")
    return files


@pytest.mark.parametrize("what", ["unreadable", "not closed", "not manifold", "not orientable", "not triangles"])
def test_bad_mesh_files(tmp_path, what):
    fname, needle = _bad_mesh_files(tmp_path)[what]
    p = tmp_path / "c.toml"
    p.write_text(f"[surface]\nshape = 'file'\npath = '{fname}'\n")
    for cmd in (["run", str(p), "--out", str(tmp_path / "out")], ["check", str(p)]):
        res = runner.invoke(app, cmd)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and needle in lines[0] and fname in lines[0], res.stderr
        assert not (tmp_path / "out").exists()


def test_good_mesh_file_runs(tmp_path):
    """A convex-hull triangulation of 200 points read from STL runs, with the area of its sphere. Its flat facets
    make the first step an O(1) change (U_H 15.4 → 5.35 at τ = 0.01) with an area drift of 3.2e-3 under either area
    rule; the default loop of adaptive runs (T_A = 0.02, docs/numerics.md §13) removes it over a few T_A (measured
    −6.7e-4 at t = 0.05, −2.1e-4 at t = 0.1; the per-step rule: 1.5e-7 at t = 0.1)."""
    from scipy.spatial import ConvexHull
    import numpy as np

    g = (1 + 5**0.5) / 2
    i = np.arange(200) + 0.5
    z = 1 - 2 * i / 200
    P = np.stack([np.sqrt(1 - z**2) * np.cos(2 * np.pi * i / g), np.sqrt(1 - z**2) * np.sin(2 * np.pi * i / g), z], 1)
    _write_mesh(tmp_path / "ball.stl", P, [("triangle", ConvexHull(P).simplices)])
    p = tmp_path / "c.toml"
    p.write_text("[surface]\nshape = 'file'\npath = 'ball.stl'\n[time]\ndt = 1e-2\nt_end = 0.1\n[output]\nvtk_every = 0\n")
    res = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert abs(s["area_drift"]) < 5e-4 and s["area"] == pytest.approx(4 * np.pi, rel=0.05)


def test_a_cadence_override_replaces_the_files_other_form(tmp_path):
    """examples/nsh_sym_demo.toml gives vtk_dt: --set output.vtk_every=0 switches the ParaView output off (it was
    refused as 'give vtk_every or vtk_dt, not both'); both forms in one file are still an error."""
    demo = ROOT / "examples" / "nsh_sym_demo.toml"
    res = runner.invoke(app, ["check", str(demo), "--set", "output.vtk_every=0"])
    assert res.exit_code == 0, res.output
    import lipidflow

    cfg = lipidflow.load_config(demo, overrides={"output.vtk_every": 0})
    assert cfg.output.cadence("vtk") == ("every", 0) and cfg.output.vtk_dt is None
    both = tmp_path / "both.toml"
    both.write_text(demo.read_text().replace("vtk_dt = 0.05", "vtk_dt = 0.05\nvtk_every = 3"))
    res = runner.invoke(app, ["check", str(both)])
    assert res.exit_code == 2 and "not both" in res.output
