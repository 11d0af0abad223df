"""The public Python API: load_config / run / open_run, and step-level control of a Simulation."""
import math

import numpy as np
import pytest

import lipidflow
from lipidflow import IterationInterval, Simulation, TimeInterval
from lipidflow.diagnostics.record import RowMismatch
from lipidflow.io.csvlog import CSVLog

CASE = """
[surface]
shape = "sphere"
maxh = 0.45
perturbation = [ { l = 3, m = 2, amplitude = 0.2 } ]
[model]
name = "nsh"
[time]
scheme = "euler"
adaptive = false
dt = 1e-2
t_end = 0.05
[mesh]
motion = "bgn"
[constraints]
area_relaxation_time = 0.0
[output]
vtk_every = 0
plot = false
"""


@pytest.fixture
def case(tmp_path):
    p = tmp_path / "case.toml"
    p.write_text(CASE)
    return p


def test_load_config_overrides_dict_and_strings_agree(case):
    a = lipidflow.load_config(case, overrides={"time.t_end": 0.03, "model.immobility": "material"})
    b = lipidflow.load_config(case, overrides=["time.t_end=0.03", "model.immobility=material"])
    assert a == b and a.time.t_end == 0.03 and a.model.immobility == "material"
    with pytest.raises(lipidflow.ConfigError, match="model.kappa"):
        lipidflow.load_config(case, overrides={"model.kappa": -1.0})


def test_run_and_open_run(case, tmp_path):
    cfg = lipidflow.load_config(case)
    run = lipidflow.run(cfg, out=tmp_path / "x")
    assert run.status == "finished" and run.summary["steps"] == 5
    again = lipidflow.open_run(tmp_path / "x")
    e = again.energy
    assert list(e["step"]) == [0, 1, 2, 3, 4, 5] and e["t"].iloc[-1] == pytest.approx(0.05)
    assert again.config.model_dump(exclude={"meta"}) == cfg.model_dump(exclude={"meta"})
    assert set(again.timings.columns) >= {"t_assembly", "t_factorization", "t_solve"}
    with pytest.raises(lipidflow.ConfigError, match="not empty"):  # never overwritten silently
        lipidflow.run(cfg, out=tmp_path / "x")
    with pytest.raises(FileNotFoundError):
        lipidflow.open_run(tmp_path / "nothing")


def test_step_level_control_and_schedules(case):
    sim = lipidflow.build_simulation(lipidflow.load_config(case, overrides={"time.t_end": 0.1}))
    every2, timed, seen = [], [], []
    sim.add_callback(lambda s: every2.append(s.clock.step), IterationInterval(2))
    sim.add_callback(lambda s: timed.append(s.clock.step), TimeInterval(0.025))
    sim.add_callback(lambda s: seen.append(s.diagnostics["U_H"]))
    for sched in (e.schedule for e in sim.entries):
        sched.start(sim)
    for _ in range(8):
        sim.step()
    assert every2 == [2, 4, 6, 8]
    assert timed == [3, 5, 8]  # the first steps at or past t = 0.025, 0.05, 0.075
    assert sim.clock.step == 8 and sim.clock.t == pytest.approx(0.08) and len(seen) == 8
    assert seen[-1] < seen[0]  # the bending energy relaxes


def test_simulation_built_by_hand_equals_the_config_built_one(case):
    from lipidflow.geometry.surfaces import Perturbation, sphere
    from lipidflow.loop.contact import ContactCheck
    from lipidflow.models import NSHParams, SurfaceNavierStokesHelfrich
    from lipidflow.timestepping.ale import ALEStepper

    model = SurfaceNavierStokesHelfrich(NSHParams())
    surface = sphere(1.0, 0.45, [Perturbation(3, 2, 0.2)])
    # the config's [contact] check (on by default) is the loop's contact part
    sim = Simulation(model, surface, ALEStepper(model, surface, 1e-2), t_end=0.05, contact=ContactCheck())
    sim.initialize()
    assert sim.run() == "finished" and sim.clock.step == 5
    ref = lipidflow.build_simulation(lipidflow.load_config(case))
    ref.run()
    assert sim.row == ref.row  # the same numbers, bit for bit


def test_a_callback_can_stop_the_run_and_it_resumes_bitwise(case, tmp_path):
    cfg = lipidflow.load_config(case)
    lipidflow.run(cfg, out=tmp_path / "ref")

    def stop_at_2(sim):
        if sim.clock.step == 2:
            sim.request_stop("enough")

    with pytest.raises(KeyboardInterrupt):
        lipidflow.run(cfg, out=tmp_path / "part", callbacks=[(stop_at_2, IterationInterval(1))])
    part = lipidflow.open_run(tmp_path / "part")
    assert part.status == "interrupted" and "enough at step 2" in part.summary["message"]
    lipidflow.run(cfg, out=tmp_path / "part", resume=True)
    assert (tmp_path / "part" / "energy.csv").read_bytes() == (tmp_path / "ref" / "energy.csv").read_bytes()


def test_a_row_with_a_missing_or_extra_key_is_an_error(case, tmp_path):
    sim = lipidflow.build_simulation(lipidflow.load_config(case, {"contact.check": False}))   # the core columns
    d = dict(sim.diagnostics)
    d.pop("U_H")
    with pytest.raises(RowMismatch, match="missing \\['U_H'\\]"):
        sim.record.row(0, 0.0, 0.01, d, 0.0, 0.0)
    with pytest.raises(RowMismatch, match="extra \\['bogus'\\]"):
        sim.record.row(0, 0.0, 0.01, {**sim.diagnostics, "bogus": 1.0}, 0.0, 0.0)
    log = CSVLog(tmp_path / "e.csv", ["step", "a"])
    with pytest.raises(ValueError):
        log.write({"step": 1, "a": 1.0, "b": 2.0})
    with pytest.raises(ValueError, match="lacks"):
        log.write({"step": 1})
    log.close()


def test_energy_law_columns(case, tmp_path):
    e = lipidflow.run(lipidflow.load_config(case), out=tmp_path / "x").energy
    E, D, dt = e["E_total"].to_numpy(), e["dissipation"].to_numpy(), e["dt"].to_numpy()
    r = (E[1:] - E[:-1]) / dt[1:] + D[1:]
    np.testing.assert_allclose(e["energy_residual"].to_numpy()[1:], r, rtol=1e-12, atol=1e-12)
    assert math.isclose(e["area_drift"].iloc[-1], e["area"].iloc[-1] / e["area"].iloc[0] - 1, rel_tol=1e-9,
                        abs_tol=1e-12)


def test_output_cadence_in_simulated_time_and_bitwise_resume(case, tmp_path):
    """csv_dt: a row at the first step at or past each multiple of Δt (and the last step); a resumed run
    continues the same schedule."""
    case.write_text(CASE.replace("vtk_every = 0\n", ""))
    over = {"time.t_end": 0.1, "output.csv_dt": 0.025, "output.vtk_dt": 0.05, "output.checkpoint_dt": 0.03}
    cfg = lipidflow.load_config(case, overrides=over)
    ref = lipidflow.run(cfg, out=tmp_path / "ref")
    assert list(ref.energy["step"]) == [0, 3, 5, 8, 10]
    assert sorted(p.name for p in (ref.path / "paraview").glob("*.vtu")) == [
        "fields_0000000.vtu", "fields_0000005.vtu", "fields_0000010.vtu"]
    with pytest.raises(KeyboardInterrupt):  # interrupted after step 4 (a run that ends writes its last row too)
        lipidflow.run(cfg, out=tmp_path / "part",
                      callbacks=[(lambda s: s.request_stop("test") if s.clock.step == 4 else None, None)])
    lipidflow.run(cfg, out=tmp_path / "part", resume=True)
    assert (tmp_path / "part" / "energy.csv").read_bytes() == (ref.path / "energy.csv").read_bytes()
    with pytest.raises(lipidflow.ConfigError, match="csv_every .* or csv_dt"):
        lipidflow.load_config(case, overrides={"output.csv_dt": 0.1, "output.csv_every": 2})
