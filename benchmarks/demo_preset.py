"""Wall time of ``lipidflow figure results --preset demo`` (the four-model figure) for the work tree against a git
revision, interleaved and repeated (the machine's speed drifts by ±10 % between runs minutes apart), with the
crossing times t(17), t(11.5), t(10) of each model's U_H so that cost is compared at a stated accuracy.

    .venv/bin/python benchmarks/demo_preset.py --ref 59bd557^ --repeats 2     # ~8 min on 2 cores

The revision is checked out into a temporary folder (``git worktree``, removed afterwards) and run with this
environment's Python and PYTHONPATH pointing at its ``src``. Prints per run: wall s, steps (accepted + rejected) per
model and the crossing times; then the median wall time of each side, their ratio (work tree / revision) and the
ratio of each interleaved pair (less sensitive to the drift).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lipidflow.paper import crossing_time

ROOT = Path(__file__).resolve().parents[1]
MODELS = ("be", "lh", "nsh_sym", "nsh_asym")
LEVELS = (17.0, 11.5, 10.0)


def crossings(csv: Path) -> list[float]:
    """First times U_H falls to 17, 11.5, 10 (:func:`lipidflow.paper.crossing_time` on the rows of energy.csv)."""
    data = np.genfromtxt(csv, delimiter=",", names=True)
    out = [crossing_time(data["t"], data["U_H"], level) for level in LEVELS]
    return [float("nan") if x is None else x for x in out]


def run_once(src: Path, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "lipidflow", "figure", "results", "--preset", "demo", "--out", str(out),
                    "--force"], check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    res = {"wall": wall}
    for m in MODELS:
        s = json.loads((out / m / "summary.json").read_text())
        res[m] = (s["steps"], s.get("rejected_steps", 0), crossings(out / m / "energy.csv"))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", required=True, help="git revision to compare with (e.g. 59bd557^)")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="lipidflow_bench_"))
    old = tmp / "ref"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(old), args.ref], check=True)
    walls = {"tree": [], "ref": []}
    try:
        for i in range(args.repeats):
            for side, src in (("ref", old / "src"), ("tree", ROOT / "src")):
                r = run_once(src, tmp / f"{side}_{i}")
                walls[side].append(r["wall"])
                cells = "; ".join(f"{m} {r[m][0]}+{r[m][1]} t=" + "/".join(f"{x:.4f}" for x in r[m][2]) for m in MODELS)
                print(f"{side:4s} run {i}: {r['wall']:.1f} s   {cells}", flush=True)
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
        shutil.rmtree(tmp, ignore_errors=True)
    med = {k: statistics.median(v) for k, v in walls.items()}
    pairs = [t / r for t, r in zip(walls["tree"], walls["ref"])]
    print(f"median wall: work tree {med['tree']:.1f} s, {args.ref} {med['ref']:.1f} s, "
          f"ratio {med['tree'] / med['ref']:.3f}; per pair " + ", ".join(f"{x:.3f}" for x in pairs) +
          f" (median {statistics.median(pairs):.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
