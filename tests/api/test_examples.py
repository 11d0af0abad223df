"""Every shipped example works: each ``examples/*.toml`` is parsed and validated as it is, passes
:func:`lipidflow.check_config` on this machine, and runs two steps (coarsened to maxh ≥ 0.4, no ParaView
output, no figure) through the Python API. The sweep file is read with its runs checked, and its first run is
run the same way."""
from __future__ import annotations

from pathlib import Path

import pytest

import lipidflow
from lipidflow.config import read_toml
from lipidflow.sweep import load_sweep

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.toml"))
COARSEST = 0.4   # the tests' mesh size: ~2.6k DOFs on the unit sphere, about a second for two steps

#: what makes a two-step run cheap, whatever the example asks (as --set items)
CHEAP = ["time.max_steps=2", "output.vtk_every=0", "output.plot=false"]


def _cheap(cfg: lipidflow.RunConfig) -> list[str]:
    return [*CHEAP, f"surface.maxh={max(cfg.surface.maxh, COARSEST)!r}"]


def test_the_examples_are_there():
    names = {p.name for p in EXAMPLES}
    assert {"nsh_sym_demo.toml", "be_demo.toml", "lh_demo.toml", "sweep_demo.toml"} <= names and len(names) >= 10


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_parses_checks_and_runs_two_steps(path, tmp_path):
    if "sweep" in read_toml(path, "example"):
        spec = load_sweep(path)                       # every run parsed, validated and check_config-ed
        assert spec.runs
        base, overrides = spec.base, list(spec.runs[0].overrides)
    else:
        base, overrides = path, []
    cfg = lipidflow.load_config(base, overrides)
    assert lipidflow.check_config(cfg)                # this machine can hold it at the example's own maxh
    cheap = lipidflow.load_config(base, [*overrides, *_cheap(cfg)])
    run = lipidflow.run(cheap, out=tmp_path / "run")
    assert run.status == "finished" and run.summary["steps"] == 2, run.summary
    assert list(run.energy["step"]) == [0, 1, 2]
    assert run.config.model.name == cfg.model.name
