"""Checkpoint/restart (issue 5.1): an interrupted and resumed run reproduces the uninterrupted one bit for bit;
SIGTERM checkpoints and exits 130; failure handling (issue 5.2)."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lipidflow.timestepping.schemes import get_scheme, scheme_names
from typer.testing import CliRunner

from lipidflow.cli import app
from lipidflow.io.checkpoint import load_checkpoint

runner = CliRunner()

CASE = """
[surface]
shape = "sphere"
maxh = 0.45
perturbation = [ {{ l = 3, m = 2, amplitude = 0.2 }} ]
[model]
name = "{model}"
[time]
dt = 1e-2
t_end = {t_end}
{time_extra}
[output]
vtk_every = 4
checkpoint_every = 3
"""


def _case(tmp_path, model="lh", t_end=0.08, time_extra=""):
    p = tmp_path / f"{model}.toml"
    p.write_text(CASE.format(model=model, t_end=t_end, time_extra=time_extra))
    return p


def _run(*args):
    return subprocess.run([sys.executable, "-m", "lipidflow", "run", *map(str, args), "--quiet"],
                          capture_output=True, text=True, timeout=600)


ADAPTIVE_BDF2 = 'scheme = "bdf2"\nadaptive = true\ntol = 1e-5'
FIXED = {name: f'scheme = "{name}"\nadaptive = false' for name in scheme_names()}   # every registered scheme


REPARAMETRIZED = "tol = 1e-4\n[mesh]\nreparametrize_dt = 0.02"   # the defaults; passes carry the estimator's levels
REMESHED = "tol = 1e-4\n[remesh]\nenabled = true\nevery = 3"   # the defaults; the checkpoint holds the new mesh


@pytest.mark.parametrize("model,time_extra", [("nsh", FIXED["euler"]), ("lh", FIXED["euler"]), ("lh", FIXED["bdf2"]),
                                              ("lh", ADAPTIVE_BDF2), ("nsh", ""), ("nsh", REPARAMETRIZED),
                                              ("lh", REMESHED)],
                         ids=["nsh-euler", "lh-euler", "lh-bdf2", "lh-bdf2-adaptive", "nsh-defaults",
                              "nsh-reparametrized", "lh-remeshed"])
def test_interrupted_and_resumed_run_is_bitwise_identical(tmp_path, model, time_extra):
    """Also for the multistep scheme with step-size control: its history (V^{n−1}, w, β^{n−1}, the estimator's
    levels and step sizes) and the controller's state are in the checkpoint."""
    case = _case(tmp_path, model, time_extra=time_extra)
    ref, part = tmp_path / "ref", tmp_path / "part"
    assert _run(case, "--out", ref).returncode == 0
    # stop after 5 steps (a checkpoint is written on exit), then resume to t_end
    stop = min(5, json.loads((ref / "summary.json").read_text())["steps"] - 2)   # stop before the end
    assert _run(case, "--out", part, "--set", f"time.max_steps={stop}").returncode == 0
    assert json.loads((part / "summary.json").read_text())["steps"] == stop
    res = _run(case, "--out", part, "--resume")
    assert res.returncode == 0, res.stderr
    assert (part / "energy.csv").read_text() == (ref / "energy.csv").read_text()
    a, ma = load_checkpoint(ref)
    b, mb = load_checkpoint(part)
    adaptive = "adaptive = false" not in time_extra      # the defaults ("") are adaptive
    # fixed τ: 8 steps of τ, the first of them taken as the scheme's graded start (bdf2: 4 halvings, so the
    # stop after 5 steps falls inside it and the resumed run continues it)
    fixed_steps = 8 + get_scheme(time_extra.split('"')[1]).startup_levels if not adaptive else None
    assert ma["step"] == mb["step"] == (fixed_steps if not adaptive else ma["step"])
    if adaptive:   # the step sizes did change; the rejected-step count went through the checkpoint
        dts = np.loadtxt(ref / "energy.csv", delimiter=",", skiprows=1, usecols=2)
        assert dts.max() > 1.5 * dts.min()
        rejected = json.loads((ref / "summary.json").read_text())["rejected_steps"]
        assert json.loads((part / "summary.json").read_text())["rejected_steps"] == rejected
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    # the series has every frame of the uninterrupted run (plus the frame written where the first part stopped)
    assert {p.name for p in (ref / "paraview").glob("*.vtu")} <= {p.name for p in (part / "paraview").glob("*.vtu")}
    assert (part / "paraview" / "fields.pvd").read_text().count("<DataSet") == len(list((part / "paraview").glob("*.vtu")))


def test_sigterm_checkpoints_marks_interrupted_and_resumes(tmp_path):
    case = _case(tmp_path, "nsh", t_end=3.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "lipidflow", "run", str(case), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline:
        f = out / "energy.csv"
        if f.is_file() and len(f.read_text().splitlines()) >= 5:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and "SIGTERM" in s["message"]
    _, meta = load_checkpoint(out)
    # steps 1..3 were logged before the signal; it may land between two steps (then no 4th one is taken)
    assert meta["step"] == s["steps"] >= 3
    rows = (out / "energy.csv").read_text().splitlines()
    assert len(rows) == s["steps"] + 2  # header + steps 0..n: nothing lost, nothing half-written
    res = _run(case, "--out", out, "--resume", "--set", "time.t_end=0.1")
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "finished"


def test_resume_errors_are_input_errors(tmp_path):
    case = _case(tmp_path, "nsh", t_end=0.02)
    res = runner.invoke(app, ["run", str(case), "--out", str(tmp_path / "none"), "--resume"])
    assert res.exit_code == 2 and "no checkpoint" in res.stderr and not (tmp_path / "none").exists()
    out = tmp_path / "out"
    assert runner.invoke(app, ["run", str(case), "--out", str(out)]).exit_code == 0
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--resume", "--set", "model.kappa=0.3"])
    assert res.exit_code == 2 and "another config" in res.stderr and "model.kappa" in res.stderr
    before = (out / "energy.csv").read_text()
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--resume", "--force"])
    assert res.exit_code == 2
    assert (out / "energy.csv").read_text() == before


def test_failure_keeps_last_checkpoint_and_halve_dt_recovers(tmp_path, monkeypatch):
    from lipidflow.timestepping import ale

    real_step = ale.ALEStepper.step
    calls = {"n": 0}

    def flaky(self):  # fail every step with dt > 6e-3 after step 4: halving once recovers
        calls["n"] += 1
        if self.step_count >= 4 and self.dt > 6e-3:
            raise ale.SolveError("factorisation failed: injected")
        return real_step(self)

    monkeypatch.setattr(ale.ALEStepper, "step", flaky)
    case = _case(tmp_path, "nsh", t_end=0.08, time_extra=FIXED["euler"])
    out = tmp_path / "stop"
    res = runner.invoke(app, ["run", str(case), "--out", str(out)])
    assert res.exit_code == 3 and "step 5" in res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["steps"] == 4
    _, meta = load_checkpoint(out)
    assert meta["step"] == 3  # the last good periodic checkpoint is kept
    out2 = tmp_path / "halve"
    res = runner.invoke(app, ["run", str(case), "--out", str(out2), "--set", "time.on_failure=halve_dt"])
    assert res.exit_code == 0, res.stderr
    s = json.loads((out2 / "summary.json").read_text())
    assert s["status"] == "finished" and s["dt_halvings"] == 1 and s["dt_final"] == pytest.approx(5e-3)
    assert s["t"] == pytest.approx(0.08)
    assert "retrying with dt=0.005" in (out2 / "run.log").read_text()


def test_mesh_quality_bound_is_a_failure(tmp_path):
    case = _case(tmp_path, "nsh", t_end=0.02)
    res = runner.invoke(app, ["run", str(case), "--out", str(tmp_path / "o"), "--set", "solver.min_angle_deg=59"])
    assert res.exit_code == 3 and "solver.min_angle_deg" in res.stderr


def test_checkpoint_of_a_version_without_a_new_table_resumes(tmp_path):
    """A checkpoint written before [constraints] existed (its config lacks the table) resumes when the table is at
    its defaults, and is refused when it is not."""
    from lipidflow.io.checkpoint import save_checkpoint

    case = _case(tmp_path, "nsh", t_end=0.03)
    out = tmp_path / "out"
    assert runner.invoke(app, ["run", str(case), "--out", str(out), "--set", "time.t_end=0.02"]).exit_code == 0
    arrays, meta = load_checkpoint(out)
    meta["config"].pop("constraints")
    meta["config_fingerprint"] = "0123456789abcdef"   # an older version's hash
    save_checkpoint(out, arrays, meta)
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--resume", "--set", "constraints.volume=conserve"])
    assert res.exit_code == 2 and "constraints.volume" in res.stderr
    res = runner.invoke(app, ["run", str(case), "--out", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "summary.json").read_text())["status"] == "finished"
