"""Remeshing in a run (issue 22; docs/remeshing.md): a remesh that never fires changes nothing, a forced remesh
keeps the Stokes l = 2 decay rate, restores area and volume, and its outputs (energy.csv, summary.json, ParaView)
go on across it. validation/remeshing.py measures the same on finer meshes and on the paper experiment."""
import json
import math
import re

import ngsolve as ngs
import numpy as np
import pytest

import lipidflow
from lipidflow.geometry.harmonics import real_harmonic_cf

NEVER = {"enabled": True, "every": 0, "curvature_resolution": 0, "min_angle_deg": 0, "max_size_ratio": 1e6}


def _mode(maxh, remesh, T=2.0, tau=0.02):
    """The l = 2 mode (ρ = 0, amplitude 0.05, fixed-τ BDF2): its decay rate σ fitted to a(t) = A e^{σt} + c on
    t ≥ 0.3, and the simulation."""
    from scipy.optimize import curve_fit

    cfg = lipidflow.parse_config({
        "surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 2, "m": 0, "amplitude": 0.05}]},
        "model": {"name": "nsh", "rho": 0.0},
        "time": {"dt": tau, "t_end": T, "scheme": "bdf2", "adaptive": False},
        **({"remesh": remesh} if remesh else {})})
    sim = lipidflow.build_simulation(cfg)
    rec = []

    def amp(s_):
        s = s_.surface        # the current one: a remesh replaces it
        r = ngs.Norm(s.position)
        Y = real_harmonic_cf(2, 0, s.position / r)
        rec.append((s_.clock.t, s.integrate((r - math.sqrt(s_.state.A0 / (4 * math.pi))) * Y) / s.integrate(Y * Y),
                    s_.diagnostics["U_H"], s_.diagnostics["area"]))

    amp(sim)
    sim.add_callback(amp, lipidflow.TimeInterval(0.04))
    sim.run()
    rec = np.array(rec)
    sel = rec[:, 0] >= 0.3
    if not sel.any():
        return None, rec, sim
    p, _ = curve_fit(lambda t, A, s, c: A * np.exp(s * t) + c, rec[sel, 0], rec[sel, 1], p0=(rec[sel, 1][0], -1.7, 0))
    return p[1], rec, sim


def test_a_remesher_that_never_fires_changes_nothing():
    """[remesh] enabled with no threshold reachable: the same trajectory to 1e-12 as without the table (the monitor
    only reads the surface)."""
    _, a, _ = _mode(0.45, None, T=0.2)
    _, b, sim = _mode(0.45, NEVER, T=0.2)
    assert sim.remesher.count == 0
    assert np.allclose(a, b, rtol=1e-12, atol=1e-14)


def test_forced_remesh_keeps_the_l2_decay_rate():
    """A remesh every 10 steps (10 remeshes, the size maxh everywhere, history transferred): σ within 2 % of the run
    without. Measured +0.97 % at maxh 0.45 (+0.21 % against a run remeshed once at t = 0: the rest is the
    difference between two meshes of this size), +0.52 % at maxh 0.3 and +0.21 % at 0.2 (validation/remeshing.md
    (a)). A wrong
    transfer (V, the history, H) moves σ by far more. The area is restored exactly at each remesh and stays within
    5e-6 of A₀ (the per-step area rule's drift: ≤ 4e-9 on a mesh, up to 1.7e-6 in the first steps on a new one)."""
    s0, _, _ = _mode(0.45, None)
    s1, rec, sim = _mode(0.45, {**NEVER, "every": 10})
    assert sim.remesher.count == 10
    assert abs(s1 / s0 - 1) < 0.02, (s0, s1)
    assert np.max(np.abs(rec[:, 3] / sim.state.A0 - 1)) < 5e-6
    for e in sim.remesher.events:    # near a sphere only one of area and volume can be restored: the area
        assert e["restored"] == "area" and abs(e["area_error"]) < 1e-12


@pytest.mark.slow
def test_forced_remesh_keeps_the_l2_decay_rate_at_maxh_0_2():
    """At maxh 0.2: measured +0.21 % against the run without remeshing, +0.15 % against one remeshed once at t = 0
    (the transfer error of the 10 remeshes; validation/remeshing.md (a))."""
    s0, _, _ = _mode(0.2, None)
    s1, _, _ = _mode(0.2, {**NEVER, "every": 10})
    assert abs(s1 / s0 - 1) < 0.005, (s0, s1)


CASE = """
[surface]
shape = "ellipsoid"
axes = [1.2, 1.0, 0.7]
maxh = 0.4
[model]
name = "lh"
[time]
dt = 5e-3
t_end = 0.06
adaptive = false
[constraints]
volume = "conserve"
[remesh]
enabled = true
every = 4
curvature_resolution = 0
[output]
vtk_every = 2
"""


def test_remeshed_run_outputs_and_invariants(tmp_path):
    """A volume-constrained LH run on an ellipsoid (not near a sphere: both restored) with a remesh every 4 steps:
    each remesh restores area and volume to 1e-8; energy.csv marks the remeshes, summary.json counts them,
    run.log reports each with its energy jump; the ParaView series goes on with frames of the new meshes."""
    cfg_path = tmp_path / "case.toml"
    cfg_path.write_text(CASE)
    out = tmp_path / "run"
    lipidflow.run(lipidflow.load_config(cfg_path), out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["remeshes"] >= 3
    import pandas as pd

    df = pd.read_csv(out / "energy.csv")
    assert int(df["remeshed"].sum()) == summary["remeshes"]
    assert {"size_ratio", "curvature_resolution"} <= set(df.columns)
    assert np.max(np.abs(df["area_drift"])) < 1e-5
    log = (out / "run.log").read_text()
    assert len(re.findall(r"remeshed \(every 4 steps\)", log)) == summary["remeshes"]
    events = [e for e in re.findall(r"area ([-+.e0-9]+), volume ([-+.e0-9]+) \(restored: (\w+)\)", log)]
    assert all(w == "both" and abs(float(a)) < 1e-8 and abs(float(v)) < 1e-8 for a, v, w in events), events
    pvd = (out / "paraview" / "fields.pvd").read_text()
    frames = re.findall(r'file="([^"]+)"', pvd)
    assert len(frames) == len(list((out / "paraview").glob("fields_*.vtu"))) >= 4
    import meshio

    npts = {meshio.read(out / "paraview" / f).points.shape[0] for f in frames}
    assert len(npts) > 1          # frames of more than one mesh


def test_self_contact_stops_the_run_with_exit_3(tmp_path):
    """A flat oblate ellipsoid (semi-axes 1, 1, 0.05: its two sheets are < 0.1 apart, below 0.5 h): the first step
    ends with the one-line contact message and exit code 3; energy.csv has the step's row with its
    min_sheet_distance; with [contact] check = false nothing stops it for contact."""
    import subprocess
    import sys

    import pandas as pd

    case = tmp_path / "flat.toml"
    case.write_text('[surface]\nshape = "ellipsoid"\naxes = [1.0, 1.0, 0.05]\nmaxh = 0.3\n'
                    '[model]\nname = "nsh"\nrho = 0.0\n[time]\ndt = 1e-4\nt_end = 2e-4\nadaptive = false\n')
    run = lambda out, *extra: subprocess.run(   # noqa: E731
        [sys.executable, "-m", "lipidflow", "run", str(case), "--out", str(tmp_path / out), "--quiet", *extra],
        capture_output=True, text=True, timeout=300)
    res = run("on")
    assert res.returncode == 3, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if "self-contact" in ln]
    assert len(lines) == 1 and "sheets of the membrane" in lines[0], res.stderr
    df = pd.read_csv(tmp_path / "on" / "energy.csv")
    assert df["min_sheet_distance"].iloc[-1] < 0.15
    res = run("off", "--set", "contact.check=false")   # this flat shape then fails otherwise (inverted elements)
    assert "self-contact" not in res.stderr
