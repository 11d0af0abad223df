"""``lipidflow figure``: Fig. DW / Fig. LdGInBetaAndH data and commands, Fig. results at a tiny resolution
(runs, figure, reuse of finished runs), the snapshot-level bookkeeping."""
import json
import struct
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lipidflow import paper
from lipidflow.cli import app
from lipidflow.models.landau_helfrich import double_well

runner = CliRunner()
TWO_THIRDS = 2.0 / 3.0


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def one_line(res) -> str:
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    return lines[0]


# ------------------------------------------------------------------------------------------ Fig. DW, LdG
def test_double_well_curves_minimum_minus_varpi_at_two_thirds():
    d = paper.double_well_curves(n=101)
    beta = d["beta"]
    assert beta.min() == pytest.approx(-0.1) and beta.max() == pytest.approx(0.9)
    i = int(np.flatnonzero(beta == TWO_THIRDS)[0])
    assert [w for w, _, _ in d["left"]] == [0.5, 1.0, 2.0, 4.0]
    assert [a for _, a, _ in d["right"]] == [0.0, 5.0, 10.0, 20.0]
    for w, a, f in d["left"] + d["right"]:
        assert f[i] == pytest.approx(-w, abs=1e-12)
        assert np.all(f >= f[i] - 1e-12)  # the global minimum on [-0.1, 0.9]
        np.testing.assert_allclose(f, double_well(beta, w, a))
    # isotropic state: an inflection point for a_hat = 0, a minimum for a_hat > 0
    j = int(np.flatnonzero(beta == 0.0)[0])
    for _, a, f in d["right"]:
        if a > 0:
            assert f[j - 1] > f[j] < f[j + 1]
        else:
            assert f[j - 1] > f[j] > f[j + 1]


def test_ldg_density_curves():
    d = paper.ldg_density_curves(n=201)
    beta, H = d["beta"], d["H"]
    np.testing.assert_allclose(d["kappa0"], double_well(beta, 1.0, 0.0))  # kappa = 0: no H dependence
    for h, u in d["left"]:
        expected = 2.25 * beta**2 * 2.5 * (h - 1.5 * beta) ** 2 + double_well(beta, 1.0, 0.0)
        np.testing.assert_allclose(u, expected)
    for b, u in d["right"]:  # a parabola in H with its minimum f(beta) at H = 3/2 H0 beta
        k = int(np.argmin(u))
        assert H[k] == pytest.approx(1.5 * b, abs=(H[1] - H[0]))
        assert u.min() >= double_well(b, 1.0, 0.0) - 1e-12
    # at the ordered state and H = H0 the density is -varpi
    assert paper.ldg_density(TWO_THIRDS, 1.0, kappa=5.0) == pytest.approx(-1.0)


@pytest.mark.parametrize("cmd,stem", [("double-well", "fig_double_well"), ("ldg-density", "fig_ldg_density")])
def test_density_figure_commands(tmp_path, cmd, stem):
    out = tmp_path / "figs"
    res = runner.invoke(app, ["figure", cmd, "--out", str(out)])
    assert res.exit_code == 0, res.output
    png, pdf = out / f"{stem}.png", out / f"{stem}.pdf"
    assert png.stat().st_size > 10_000 and pdf.stat().st_size > 1_000
    assert png_size(png) == (1800, 700)
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left
    before = png.stat().st_mtime_ns
    res = runner.invoke(app, ["figure", cmd, "--out", str(out)])
    assert res.exit_code == 2 and "--force" in one_line(res) and str(png) in one_line(res)
    assert png.stat().st_mtime_ns == before
    res = runner.invoke(app, ["figure", cmd, "--out", str(out), "--force"])
    assert res.exit_code == 0, res.output


def test_figure_out_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    res = runner.invoke(app, ["figure", "double-well", "--out", str(f)])
    assert res.exit_code == 2 and "not a directory" in one_line(res)


# ------------------------------------------------------------------------------------------ snapshot levels
def test_first_crossing_nearest_step():
    U = [20.0, 18.0, 16.5, 12.0, 9.0, 5.0, 5.5]
    assert paper.first_crossing(U, 17.0) == 2        # 16.5 is nearer than 18
    assert paper.first_crossing(U, 17.9) == 1
    assert paper.first_crossing(U, 10.0) == 4        # 9 nearer than 12
    assert paper.first_crossing(U, 25.0) == 0        # already below at t = 0
    assert paper.first_crossing(U, 4.0) is None


class FakeRecorder(paper.SnapshotRecorder):
    """The recorder's bookkeeping on a scripted U_H sequence (no mesh); it is its own simulation (``clock``,
    ``stepper``)."""

    class Clock:
        step = 0

    class Stepper:
        dt_previous = 0.1

    def __init__(self, levels):
        super().__init__(levels=levels)
        self.clock, self.stepper, self.U = self.Clock(), self.Stepper(), None

    def setup(self, sim):
        pass

    def capture(self, sim, key, t):
        return {"key": key, "t": t, "step": sim.clock.step, "U_H": self.U}

    def advance(self, U, dt=0.1):
        self.stepper.dt_previous = dt
        self.clock.step += 1
        self.U = U
        self(self)


def test_recorder_levels_nearest_step_and_rollback():
    r = FakeRecorder([17.0, 10.0])
    r.U = 20.0
    r.start(r)
    r.advance(18.0)
    r.advance(16.9)                       # 17 reached: step 2 (16.9) is nearer than step 1 (18)
    r.advance(10.2)                       # rolled back below, then retried with a smaller step
    r.advance(9.0)                        # (would give 10 at step 4 ...)
    r.clock.step = 3                      # ... but the run restores step 3 and retries with dt/2
    r.advance(9.9, dt=0.05)
    r.finish(r, "finished")
    snaps = {s["key"]: s for s in r.snapshots}
    assert list(snaps) == ["initial", "U_H=17", "U_H=10", "final"]
    assert snaps["U_H=17"]["step"] == 2 and snaps["U_H=17"]["t"] == pytest.approx(0.2)
    assert snaps["U_H=10"]["step"] == 4 and snaps["U_H=10"]["U_H"] == 9.9
    assert snaps["U_H=10"]["t"] == pytest.approx(0.35) and snaps["final"]["t"] == pytest.approx(0.35)


# ------------------------------------------------------------------------------------------ Fig. results
def test_results_configs_are_the_papers():
    cfgs = paper.results_configs("paper")
    assert list(cfgs) == ["be", "nsh_sym", "lh", "nsh_asym"]
    for c in cfgs.values():
        assert c.surface.maxh == 0.1 and c.time.dt == 1e-3 and c.time.t_end == 10.0
        assert [(p.l, p.m, p.amplitude) for p in c.surface.perturbation] == [(5, 3, 0.5)]
        assert c.model.xi == 0 and c.model.upsilon == c.model.M == c.model.rho == 1.0
        assert c.initial.field_values() == ({} if c.model.name == "nsh" else {"beta": TWO_THIRDS})
        assert c.initial.velocity == [0, 0, 0]
    be, lh = cfgs["be"].model, cfgs["lh"].model
    assert (be.a, be.b, be.c, be.L) == (0.0, -27.0, 13.5, 0.1)
    assert (lh.a_hat, lh.varpi, lh.kappa, lh.kappa_bar, lh.H0, lh.H0_hat, lh.L) == (0, 1, 0.2, 0.2, -1.77, 0, 0.1)
    assert (cfgs["nsh_sym"].model.H0, cfgs["nsh_asym"].model.H0) == (0.0, -1.77)
    assert cfgs["nsh_sym"].model.kappa == 0.2
    assert all(c.time.scheme == "bdf2" and c.time.adaptive for c in cfgs.values())
    demo = paper.results_configs("demo", overrides=["model.immobility=material"])
    assert all(c.surface.maxh == 0.3 and c.time.adaptive and c.model.immobility == "material"
               for c in demo.values())
    accurate = paper.results_configs("accurate")
    assert all(c.surface.maxh == 0.17 and c.time.adaptive and c.time.tol == 1e-3 for c in accurate.values())
    euler = paper.results_configs("demo-euler")
    assert all(c.time.scheme == "euler" and not c.time.adaptive and c.time.dt == 1e-2 for c in euler.values())


def test_results_bad_preset_exit_2(tmp_path):
    res = runner.invoke(app, ["figure", "results", "--preset", "huge", "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and "--preset" in one_line(res)
    assert not (tmp_path / "r").exists()


def test_results_tiny_runs_draws_and_reuses(tmp_path):
    out = tmp_path / "res"
    res = runner.invoke(app, ["figure", "results", "--preset", "tiny", "--out", str(out)])
    assert res.exit_code == 0, res.output
    png = out / "fig_results.png"
    assert png.stat().st_size > 50_000 and (out / "fig_results.pdf").stat().st_size > 10_000
    assert png_size(png) == (2400, 1240)
    mtimes = {}
    for name in ("be", "nsh_sym", "lh", "nsh_asym"):
        s = json.loads((out / name / "summary.json").read_text())
        assert s["status"] == "finished" and s["t"] == pytest.approx(0.05)
        snaps = paper.load_snapshots(out / name / "snapshots.npz")
        assert {"initial", "final"} <= set(snaps) and snaps["final"]["t"] == pytest.approx(0.05)
        assert snaps["final"]["tris"].shape[1:] == (3, 3)
        assert snaps["final"]["beta"].shape == snaps["final"]["tris"].shape[:2]
        mtimes[name] = (out / name / "summary.json").stat().st_mtime_ns
    assert np.all(paper.load_snapshots(out / "nsh_sym" / "snapshots.npz")["final"]["beta"]
                  == np.float32(TWO_THIRDS))
    # the figure exists: refused without --force
    res = runner.invoke(app, ["figure", "results", "--preset", "tiny", "--out", str(out)])
    assert res.exit_code == 2 and "fig_results.png" in one_line(res)
    # --force: the figure is redrawn, the finished runs with the same config are reused
    res = runner.invoke(app, ["figure", "results", "--preset", "tiny", "--out", str(out), "--force"])
    assert res.exit_code == 0, res.output
    assert res.stdout.count(": reuse,") == 4
    assert {n: (out / n / "summary.json").stat().st_mtime_ns for n in mtimes} == mtimes  # not rerun
    # another config in the same folders: refused without --force, naming the run folder; nothing touched
    png.unlink()
    (out / "fig_results.pdf").unlink()
    res = runner.invoke(app, ["figure", "results", "--preset", "tiny", "--out", str(out), "--t-end", "0.03"])
    assert res.exit_code == 2 and str(out / "be") in one_line(res) and "different config" in one_line(res)
    assert {n: (out / n / "summary.json").stat().st_mtime_ns for n in mtimes} == mtimes


def test_results_conflicting_run_folder_needs_force(tmp_path):
    out = tmp_path / "res"
    (out / "lh").mkdir(parents=True)
    (out / "lh" / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    res = runner.invoke(app, ["figure", "results", "--preset", "tiny", "--out", str(out)])
    assert res.exit_code == 2
    msg = one_line(res)
    assert str(out / "lh") in msg and "--force" in msg
    assert (out / "lh" / "summary.json").is_file() and not (out / "be").exists()
