"""``lipidflow sweep``: a 2 x 2 sweep on a LocalCluster with one run failing on purpose and one worker killed
mid-run, resuming (finished runs skipped), --retry-failed, and bad input (one line, exit 2, nothing written).

The tests of the real sweep share one module-scoped sweep and run in file order (the last one mutates it).
"""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import psutil
import pytest
from typer.testing import CliRunner

from lipidflow.cli import app
from lipidflow.sweep import FAIL_MATCH_ENV, fit_cluster, load_sweep, run_command, run_name, toml_value

ROOT = Path(__file__).resolve().parents[2]

runner = CliRunner()

BASE = """
[surface]
shape = "sphere"
maxh = 0.45
perturbation = [ { l = 2, m = 0, amplitude = 0.1 } ]
[model]
name = "nsh"
[time]
dt = 1e-2
t_end = 0.03
[output]
vtk_every = 0
plot = false
"""

SWEEP = """
base = "case.toml"
[sweep]
"model.kappa" = [0.1, 0.2]
"time.t_end" = [0.02, 0.03]
"""

RUNS = {  # folder name -> (kappa, t_end)
    "model.kappa=0.1__time.t_end=0.02": ("0.1", "0.02"),
    "model.kappa=0.1__time.t_end=0.03": ("0.1", "0.03"),
    "model.kappa=0.2__time.t_end=0.02": ("0.2", "0.02"),
    "model.kappa=0.2__time.t_end=0.03": ("0.2", "0.03"),
}
FAIL_RUN = "model.kappa=0.2__time.t_end=0.02"  # fails for real through the test hook (sparse Cholesky)


def _rows(out: Path) -> dict[str, dict]:
    with open(out / "sweep.csv", newline="") as fh:
        return {r["run_dir"]: r for r in csv.DictReader(fh)}


def _mtimes(out: Path) -> dict[str, int]:
    return {n: (out / n / "summary.json").stat().st_mtime_ns for n in RUNS if (out / n / "summary.json").exists()}


def _kill_worker_mid_run(sweep_pid: int, deadline: float):
    """SIGKILL the dask worker process running a (non-failing) simulation while that simulation runs.

    (Early, in its set-up: a run of 2-3 steps at this resolution may be over within a second on an idle
    machine. Whether the rescheduled run restarts or resumes is decided by run_command, tested below.)
    """
    sweep = psutil.Process(sweep_pid)
    while time.monotonic() < deadline and sweep.is_running() and sweep.status() != psutil.STATUS_ZOMBIE:
        try:
            for p in sweep.children(recursive=True):
                cmd = p.cmdline()
                if "lipidflow" not in cmd or "run" not in cmd or "--out" not in cmd:
                    continue
                rundir = Path(cmd[cmd.index("--out") + 1])
                worker = p.parent()
                if rundir.name == FAIL_RUN or worker is None or worker.pid == sweep_pid:
                    continue
                if time.time() - p.create_time() > 0.5:  # the simulation subprocess is running
                    os.kill(worker.pid, signal.SIGKILL)
                    return rundir.name, worker.pid
        except psutil.Error:
            pass
        time.sleep(0.1)
    return None, None


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "case.toml").write_text(BASE)
    (d / "sweep.toml").write_text(SWEEP)
    out = d / "out"
    env = {**os.environ, FAIL_MATCH_ENV: FAIL_RUN}
    t0 = time.monotonic()
    with open(d / "stdout.txt", "w") as so, open(d / "stderr.txt", "w") as se:
        proc = subprocess.Popen([sys.executable, "-m", "lipidflow", "sweep", str(d / "sweep.toml"), "--out",
                                 str(out), "--workers", "2"], stdout=so, stderr=se, env=env, text=True)
        try:
            killed, worker_pid = _kill_worker_mid_run(proc.pid, time.monotonic() + 150)
            code = proc.wait(timeout=240)
        finally:
            if proc.poll() is None:
                proc.kill()
    return SimpleNamespace(dir=d, out=out, code=code, killed=killed, worker_pid=worker_pid,
                           seconds=time.monotonic() - t0, stdout=(d / "stdout.txt").read_text(),
                           stderr=(d / "stderr.txt").read_text())


def test_sweep_runs_fails_one_and_survives_a_killed_worker(swept):
    out = swept.out
    assert swept.code == 3, swept.stderr  # one run failed
    assert swept.killed is not None, "no worker was caught mid-run"
    rows = _rows(out)
    assert set(rows) == set(RUNS)
    for name, (kappa, t_end) in RUNS.items():
        r = rows[name]
        assert (r["model.kappa"], r["time.t_end"]) == (kappa, t_end)
        assert (out / name).is_dir()
        if name == FAIL_RUN:
            assert r["status"] == "failed"
            assert "run failed" in r["reason"] and "non-finite" in r["reason"], r["reason"]
            assert json.loads((out / name / "summary.json").read_text())["status"] == "failed"
            continue
        assert r["status"] == "finished" and r["reason"] == "", r
        n = round(float(t_end) / 1e-2)
        assert int(r["steps"]) == n and float(r["t"]) == pytest.approx(float(t_end))
        for k in ("wall_time_s", "ndofs", "U_H", "E_total", "area", "volume", "radius_equivalent"):
            assert float(r[k]) > 0, k
        s = json.loads((out / name / "summary.json").read_text())
        assert s["status"] == "finished" and float(r["U_H"]) == pytest.approx(s["U_H"], rel=1e-12)
    assert float(rows["model.kappa=0.2__time.t_end=0.03"]["U_H"]) == pytest.approx(
        2 * float(rows["model.kappa=0.1__time.t_end=0.03"]["U_H"]), rel=1e-3)  # U_H = ∫ κ/2 H²
    # the run on the killed worker was retried (or resumed) on the restarted worker and has every row once
    log = (out / "logs" / f"{swept.killed}.log").read_text()
    assert log.count("=== attempt") >= 2, log
    energy = list(csv.DictReader(open(out / swept.killed / "energy.csv")))
    assert [int(e["step"]) for e in energy] == list(range(int(rows[swept.killed]["steps"]) + 1))
    assert "[4/4]" in swept.stderr
    how = "resumed from its checkpoint" if "--resume" in log else "restarted"
    print(f"sweep with a killed worker: {swept.seconds:.1f} s; the killed run was {how}")


def test_rerun_skips_finished_and_keeps_failed(swept):
    out = swept.out
    before, rows_before = _mtimes(out), _rows(out)
    t0 = time.monotonic()
    res = runner.invoke(app, ["sweep", str(swept.dir / "sweep.toml"), "--out", str(out)])  # no --force needed
    assert res.exit_code == 3, res.output
    assert _mtimes(out) == before  # nothing rerun, not even the failed run
    assert _rows(out) == rows_before  # same statuses, reasons and values
    assert time.monotonic() - t0 < 30  # no cluster was started


def test_other_sweep_into_same_out_is_refused(swept, tmp_path):
    other = swept.dir / "other.toml"
    other.write_text('base = "case.toml"\n[sweep]\n"model.H0" = [0.0, 0.5]\n')
    before = sorted(p.name for p in swept.out.iterdir())
    res = runner.invoke(app, ["sweep", str(other), "--out", str(swept.out)])
    assert res.exit_code == 2 and "--force" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in swept.out.iterdir()) == before


def test_retry_failed_reruns_only_the_failed_run(swept):  # last: changes the shared sweep
    out = swept.out
    before = _mtimes(out)
    env = {k: v for k, v in os.environ.items() if k != FAIL_MATCH_ENV}
    res = subprocess.run([sys.executable, "-m", "lipidflow", "sweep", str(swept.dir / "sweep.toml"), "--out",
                          str(out), "--retry-failed", "--workers", "1"], capture_output=True, text=True, env=env,
                         timeout=180)
    assert res.returncode == 0, res.stderr
    rows = _rows(out)
    assert all(r["status"] == "finished" for r in rows.values()), rows
    after = _mtimes(out)
    assert after[FAIL_RUN] != before[FAIL_RUN]
    assert {n: t for n, t in after.items() if n != FAIL_RUN} == {n: t for n, t in before.items() if n != FAIL_RUN}


# ----------------------------------------------------------------------------------------------------------
# bad input: one line on stderr naming the sweep file and the key, exit 2, no output folder
BAD = [
    ("unknown key", 'base = "case.toml"\n[sweep]\n"model.kapa" = [0.1]\n', "model.kapa"),
    ("empty list", 'base = "case.toml"\n[sweep]\n"model.kappa" = []\n', "model.kappa"),
    ("not a list", 'base = "case.toml"\n[sweep]\n"model.kappa" = 0.1\n', "model.kappa"),
    ("missing base file", 'base = "nope.toml"\n[sweep]\n"model.kappa" = [0.1]\n', "nope.toml"),
    ("no base", '[sweep]\n"model.kappa" = [0.1]\n', "base"),
    ("no sweep table", 'base = "case.toml"\n', "[sweep]"),
    ("empty sweep table", 'base = "case.toml"\n[sweep]\n', "[sweep]"),
    ("unknown top-level key", 'base = "case.toml"\nsweeep = 1\n[sweep]\n"model.kappa" = [0.1]\n', "sweeep"),
    ("invalid combination", 'base = "case.toml"\n[sweep]\n"model.kappa" = [0.1, -0.1]\n', "model.kappa"),
    ("wrong type", 'base = "case.toml"\n[sweep]\n"time.dt" = ["fast"]\n', "time.dt"),
    ("duplicate value", 'base = "case.toml"\n[sweep]\n"model.kappa" = [0.1, 0.1]\n', "model.kappa"),
    ("not TOML", 'base = "case.toml"\n[sweep\n', "TOML"),
]


@pytest.mark.parametrize("what,text,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_sweep_one_line_exit_2_nothing_written(tmp_path, what, text, needle):
    (tmp_path / "case.toml").write_text(BASE)
    sw = tmp_path / "bad_sweep.toml"
    sw.write_text(text)
    out = tmp_path / "out"
    res = runner.invoke(app, ["sweep", str(sw), "--out", str(out)])
    assert res.exit_code == 2, (what, res.output)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "bad_sweep.toml" in lines[0], (what, res.stderr)
    assert not out.exists()


def test_missing_sweep_file_and_bad_workers(tmp_path):
    res = runner.invoke(app, ["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "none.toml" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    (tmp_path / "case.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(SWEEP)
    res = runner.invoke(app, ["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--workers", "0"])
    assert res.exit_code == 2 and "--workers" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_existing_output_without_sweep_is_refused(tmp_path):
    (tmp_path / "case.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(SWEEP)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    res = runner.invoke(app, ["sweep", str(tmp_path / "s.toml"), "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    # --force would delete the sweep's own inputs: refused
    res = runner.invoke(app, ["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path), "--force"])
    assert res.exit_code == 2 and "s.toml" in res.stderr and (tmp_path / "s.toml").exists()


def test_run_names_and_values_are_stable():
    assert run_name({"time.dt": 0.01, "model.kappa": 0.1}) == "model.kappa=0.1__time.dt=0.01"
    assert run_name({"solver.inverse": "umfpack"}) == "solver.inverse=umfpack"
    odd = run_name({"surface.perturbation": [{"l": 2, "m": 0, "amplitude": 0.1}]})
    assert odd == run_name({"surface.perturbation": [{"l": 2, "m": 0, "amplitude": 0.1}]})
    assert "/" not in odd and " " not in odd and len(odd) <= 120
    import tomllib

    for v in (0.1, 1e-300, -3, True, "material", "a\"b\\c", [1, 2.5], [{"l": 2, "m": 0, "amplitude": 0.1}]):
        assert tomllib.loads(f"v = {toml_value(v)}")["v"] == v
    assert fit_cluster(None, 4, cpus=2) == (2, 1)
    assert fit_cluster(None, 1, cpus=2) == (1, 1)
    assert fit_cluster(None, 100, cpus=16) == (8, 2)
    assert fit_cluster(3, 100, cpus=12) == (3, 4)


def test_example_sweep_is_valid():
    spec = load_sweep(ROOT / "examples" / "sweep_demo.toml")
    assert len(spec.runs) == 4 and spec.base == (ROOT / "examples" / "nsh_sym_demo.toml").resolve()


def test_run_command_restarts_or_resumes(tmp_path, monkeypatch):
    monkeypatch.delenv(FAIL_MATCH_ENV, raising=False)
    rd = tmp_path / "model.kappa=0.1"
    cmd = run_command("case.toml", str(rd), ["model.kappa=0.1"])
    assert cmd[1:] == ["-m", "lipidflow", "run", "case.toml", "--out", str(rd), "--quiet", "--set", "model.kappa=0.1"]
    rd.mkdir()
    assert run_command("case.toml", str(rd), [])[-1] == "--quiet"  # empty folder: a plain run
    (rd / "summary.json").write_text('{"status": "running"}')
    assert run_command("case.toml", str(rd), [])[-1] == "--force"  # partial outputs, no checkpoint: restart
    (rd / "checkpoint.npz").write_bytes(b"")
    assert run_command("case.toml", str(rd), [])[-1] == "--resume"  # checkpoint: continue
    assert run_command("case.toml", str(rd), [], fresh=True)[-1] == "--force"  # --retry-failed: from scratch
    monkeypatch.setenv(FAIL_MATCH_ENV, "kappa=0.1")
    assert "solver.inverse=sparsecholesky" in run_command("case.toml", str(rd), [])
