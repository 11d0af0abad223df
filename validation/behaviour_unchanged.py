"""Check that a refactoring left the numbers alone: run the same cases with an earlier commit and with this tree,
then compare the outputs file by file.

    .venv/bin/python validation/behaviour_unchanged.py --base eff66eb [--out /tmp/behaviour] [--quick]
        [--set solver.strategy=fresh]     # overrides for this tree only

Cases: the quick-start demo (examples/nsh_sym_demo.toml, 500 steps), short BE and LH runs (30 steps), and short
runs of the less-travelled paths (material Φ with ξ ≠ 0 for LH and NSH, the Stokes limit ρ = 0 for NSH and BE
with two Picard passes). Per case: energy.csv byte-identical, else the largest relative difference per column;
the ParaView series (pvd + vtu) byte-identical; the checkpoint's arrays equal. Timing files, summary.json,
config.toml and energy.png are not compared (wall times, versions). The earlier commit runs from a git worktree
with the same virtual environment (PYTHONPATH), one thread per run, two runs at a time.
"""
from __future__ import annotations

import argparse
import csv
import filecmp
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "demo": ("examples/nsh_sym_demo.toml", []),
    "be": ("examples/be_demo.toml", ["time.t_end=0.3", "output.vtk_dt=0.1"]),
    "lh": ("examples/lh_demo.toml", ["time.t_end=0.3", "output.vtk_dt=0.1"]),
    "lh_mat": ("examples/lh_demo.toml", ["time.t_end=0.1", "model.immobility=material", "model.xi=0.5",
                                         "surface.maxh=0.4"]),
    "nsh_mat": ("examples/nsh_asym_demo.toml", ["time.t_end=0.1", "model.immobility=material", "model.xi=0.5",
                                                "surface.maxh=0.4"]),
    "nsh_stokes": ("examples/nsh_sym_demo.toml", ["time.t_end=0.05", "model.rho=0.0", "surface.maxh=0.4"]),
    "be_stokes": ("examples/be_demo.toml", ["time.t_end=0.05", "model.rho=0.0", "surface.maxh=0.4",
                                            "solver.beta_iterations=2"]),
}


def run_case(src: Path, examples_root: Path, name: str, out: Path, extra=()) -> int:
    config, sets = CASES[name]
    cmd = [sys.executable, "-m", "lipidflow", "run", str(examples_root / config), "--out", str(out / name), "--quiet"]
    for s in (*sets, *extra):
        cmd += ["--set", s]
    env = {**os.environ, "PYTHONPATH": str(src / "src"), "OMP_NUM_THREADS": "1"}
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if res.returncode:
        print(f"{name} ({src}): exit {res.returncode}: {res.stderr.strip()[-400:]}", file=sys.stderr)
    return res.returncode


def compare_energy(a: Path, b: Path) -> str:
    if a.read_bytes() == b.read_bytes():
        return f"byte-identical ({len(a.read_text().splitlines())} lines)"
    ra, rb = list(csv.DictReader(open(a))), list(csv.DictReader(open(b)))
    if not ra or not rb or list(ra[0]) != list(rb[0]) or len(ra) != len(rb):
        return "DIFFERENT columns or length"
    worst = {}
    for k in ra[0]:
        x, y = (np.array([float(r[k]) for r in rows]) for rows in (ra, rb))
        worst[k] = float(np.abs(x - y).max() / max(np.abs(x).max(), 1e-300))
    k = max(worst, key=worst.get)
    return f"differs: max relative difference {worst[k]:.2e} (column {k})"


def compare_paraview(a: Path, b: Path) -> str:
    if not a.is_dir() and not b.is_dir():
        return "none"
    names = sorted({p.name for p in a.iterdir()} | {p.name for p in b.iterdir()})
    same = all((a / n).is_file() and (b / n).is_file() and filecmp.cmp(a / n, b / n, shallow=False) for n in names)
    return f"{len(names)} files byte-identical" if same else "DIFFERENT"


def compare_checkpoint(a: Path, b: Path) -> str:
    za, zb = np.load(a), np.load(b)
    keys = set(za.files) - {"__meta__"}
    if keys != set(zb.files) - {"__meta__"}:
        return "DIFFERENT arrays"
    return "arrays equal" if all(np.array_equal(za[k], zb[k]) for k in keys) else "DIFFERENT values"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, help="the earlier commit (e.g. eff66eb)")
    ap.add_argument("--out", type=Path, default=None, help="folder of the two run trees (default: a temp folder)")
    ap.add_argument("--quick", action="store_true", help="all cases but the 500-step demo")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for this tree's runs only (e.g. solver.strategy=fresh: keys the base lacks)")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="lipidflow-behaviour-"))
    base_tree = out / "base-src"
    if not base_tree.exists():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base_tree), args.base], check=True,
                       capture_output=True)
    names = [n for n in CASES if not (args.quick and n == "demo")]
    jobs = [(base_tree, base_tree, n, out / "base") for n in names]
    jobs += [(ROOT, base_tree, n, out / "new", args.set) for n in names]  # the base commit's examples for both
    with ThreadPoolExecutor(2) as pool:
        codes = list(pool.map(lambda j: run_case(*j), jobs))
    if any(codes):
        print(f"a run failed: exit codes {codes}", file=sys.stderr)
        return 1
    print(f"base {args.base} vs this tree ({out})")
    bad = 0
    for n in names:
        a, b = out / "base" / n, out / "new" / n
        e, p, c = (compare_energy(a / "energy.csv", b / "energy.csv"), compare_paraview(a / "paraview", b / "paraview"),
                   compare_checkpoint(a / "checkpoint.npz", b / "checkpoint.npz"))
        bad += "DIFFERENT" in e + p + c or e.startswith("differs")
        print(f"{n:11s} energy.csv {e}; paraview {p}; checkpoint {c}")
    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base_tree)], capture_output=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
