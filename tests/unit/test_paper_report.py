"""validation/paper_results.py: the report generator on synthetic run folders (no simulation)."""
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from .test_crossing_time import exact_relaxation_time, relaxation, write_fake_run

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pr():
    spec = importlib.util.spec_from_file_location("paper_results", ROOT / "validation" / "paper_results.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["paper_results"] = mod       # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(mod)
    return mod


def fake_case(runs: Path, case, tau_scale: float):
    t = np.linspace(0.0, 3.0, 301)
    for k, name in enumerate(("be", "nsh_sym", "lh", "nsh_asym")):
        tau = 0.1 * tau_scale * (1 + 0.1 * k)
        U = relaxation(t, tau=tau)
        R = 1.13
        nsh = name.startswith("nsh")
        write_fake_run(runs / case.tag / name, t, U, None if nsh else np.full_like(t, 0.6 - 0.01 * k),
                       None if nsh else np.full_like(t, 0.67),
                       np.full_like(t, 4 * math.pi * R**2), np.full_like(t, 4 / 3 * math.pi * R**3), U)
    (runs / case.tag / "fig_results.png").write_bytes(b"\x89PNG\r\n\x1a\n")


def test_report_from_synthetic_runs(tmp_path, pr, capsys):
    runs = tmp_path / "runs"
    base, mat = pr.Case(0.3, 1e-2), pr.Case(0.3, 1e-2, "material")
    fake_case(runs, base, 1.0)
    fake_case(runs, mat, 1.2)
    report = tmp_path / "report.md"
    assert pr.main(["--runs", str(runs), "--report", str(report), "--report-only"]) == 0
    text = report.read_text()
    # one table per model, the time to U_H = 10 of the BE run of the base case, the not-run cases listed
    assert text.count("| case (maxh, τ, Φ) |") == 4
    assert f"| {base.label()} | 123 | 20.000 | {exact_relaxation_time(17):.3f} |" in text
    assert f"{exact_relaxation_time(10.0):.3f}" in text
    assert "not run" in text and "0.2/0.01/jaumann" in text
    assert "| 0.600–0.670 |" in text and "| 2/3 (fixed) |" in text   # BE's β range; NSH: β ≡ 2/3
    # |material − Jaumann| of t(10) for BE: the synthetic curves differ by the factor 1.2 in the time scale
    dphi = 0.2 * exact_relaxation_time(10.0)
    assert f"| Jaumann → material, maxh 0.3, τ 1e-2 | be | " in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| Jaumann → material, maxh 0.3, τ 1e-2 | be |"))
    assert f"| {dphi:+.4f} | +20.0% |" in row
    assert (tmp_path / "paper_results_convergence.png").stat().st_size > 10_000
    assert (tmp_path / "paper_results_fig_results.png").is_file()


def test_unknown_case_is_a_one_line_error(tmp_path, pr, capsys):
    assert pr.main(["--runs", str(tmp_path), "--cases", "0.7/0.01/jaumann", "--report-only"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cases" in err[0] and "0.3/0.01/jaumann" in err[0]


def test_nothing_to_report_exit_3(tmp_path, pr, capsys):
    assert pr.main(["--runs", str(tmp_path / "none"), "--report", str(tmp_path / "r.md"), "--report-only"]) == 3
    assert not (tmp_path / "r.md").exists()
