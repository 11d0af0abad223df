#!/usr/bin/env python
"""Cost of one time step with the two linear-solver strategies, side by side (docs/numerics.md §16).

What it measures
----------------
The paper's experiment (sphere r = 1 + 0.5 Y_5^3, the Fig. results parameters of NSH H0 = 0 and of LH) with the
Euler scheme at dt = 1e-3, at maxh 0.2, 0.101, 0.064, 0.045 (about 10k, 40k, 100k, 200k DOFs). Every (size,
model, strategy) runs in a fresh process (so its peak RSS is its own): build, ``initialize()``, one first step
(for "reuse" it contains the run's one symbolic analysis), then N timed steps, each followed by the diagnostics
as in a run. Per step (mean over the N steps) it prints assembly, analysis, factorisation, preconditioner
applications (Krylov iterations; 1 = a direct solve), solve, sub-steps (the β equation of LH), diagnostics,
total step (= step + diagnostics), the ratio reuse/fresh of the total step, and peak memory.

"reuse" refactorises every few steps by its rule (linsolve.ReusingSolver), so its mean needs N ≥ 2 cycles: the
default N is 12 for reuse and 3 for fresh (whose steps are all alike). Also printed: the first step of each
strategy, the fill and memory of the factorisation (PARDISO iparm 17, 15–17), the measured cost of a numeric
factorisation in GMRES iterations (calibrates ``solver.refactor_cost``), and the growth exponent of the total
step in N (least-squares fit of log t against log N over the sizes run). Goals (issue 11): reuse/fresh ≤ 0.5 at
40k DOFs and above, ≤ 0.7 at 10k; peak memory ≤ 2.5 GB at 200k.

How to run
----------
    .venv/bin/python benchmarks/step_cost.py                  # 4 sizes × {nsh, lh} × {fresh, reuse}
    .venv/bin/python benchmarks/step_cost.py --quick          # the two smallest sizes
    .venv/bin/python benchmarks/step_cost.py --sizes 0.2,0.1 --models nsh --json out.json
    .venv/bin/python benchmarks/step_cost.py --quick --variants fresh,reuse,reuse-nr   # + reproducible mode off

Expected runtime (2 cores, idle): about 40 min for the full run (the 200k-DOF fresh steps take 1 min each),
2 min for --quick. Times are wall-clock; fill and memory are not noisy.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

DEFAULT_SIZES = (0.2, 0.101, 0.064, 0.045)  # ndofs ~ 10485 (0.2/maxh)^2: about 10k, 40k, 100k, 200k
DT = 1e-3
STEPS = {"fresh": 3, "reuse": 12}
GOAL = {"small": 0.7, "large": 0.5}          # reuse/fresh at 10k, and at >= 40k DOFs
MEM_GOAL_MB = 2560.0                         # at ~200k DOFs
MARK = "@@STEP_COST_RESULT "


# ---------------------------------------------------------------------------------------------- child
def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


VARIANTS = {"fresh": {"strategy": "fresh"}, "reuse": {"strategy": "reuse"},
            "reuse-nr": {"strategy": "reuse", "reproducible": False}}   # nr: PARDISO's reproducible mode off


def _config(model: str, maxh: float, strategy: str):
    from lipidflow.config import parse_config
    from lipidflow.paper.cases import RESULTS_RUNS

    table = {r.name: r.model for r in RESULTS_RUNS}["nsh_sym" if model == "nsh" else model]
    return parse_config({"surface": {"shape": "sphere", "maxh": maxh,
                                     "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
                         "model": dict(table), "time": {"scheme": "euler", "dt": DT},
                         "solver": dict(VARIANTS[strategy])})


def _pardiso_stats(inv) -> dict:
    p = getattr(inv, "_params", None)  # iparm of ngsolve.solvers.mkl_pardiso.MKLPardiso
    if p is None:
        return {}
    return {"factor_nnz": int(p[17]), "pardiso_mb": max(p[14], p[15] + p[16]) / 1024.0,
            "perturbed_pivots": int(p[13])}


def run_single(maxh: float, model: str, strategy: str, steps: int) -> dict:
    import ngsolve as ngs

    from lipidflow.build import build_model, build_stepper, build_surface
    from lipidflow.diagnostics import energies

    log = lambda msg: print(f"  [{model} maxh {maxh:g} {strategy}] {msg}", file=sys.stderr, flush=True)  # noqa: E731
    cfg = _config(model, maxh, strategy)
    res = {"maxh": maxh, "model": model, "strategy": strategy, "steps": steps, "source": _source_state()}
    with ngs.TaskManager():
        res["threads"] = ngs.GetNumThreads()
    surface = build_surface(cfg)
    stepper = build_stepper(cfg, build_model(cfg), surface)
    res["ndofs"] = stepper.fes.ndof
    stepper.initialize()

    def one():
        tm = stepper.step()
        t0 = time.perf_counter()
        energies.evaluate(stepper.model, stepper.surface, stepper.state)
        return {"assembly": tm.assembly, "analysis": tm.analysis, "factorization": tm.factorization,
                "solve": tm.solve, "substeps": tm.substeps, "iterations": tm.iterations,
                "factorized": int(tm.factorized), "step": tm.total, "diagnostics": time.perf_counter() - t0}

    res["first"] = one()
    log(f"ndofs {res['ndofs']}, first step {res['first']['step']:.2f} s")
    per_step = []
    for k in range(steps):
        per_step.append(one())
        log(f"step {k + 1}/{steps}: {per_step[-1]['step']:.2f} s, {per_step[-1]['iterations']} its")
    res["peak_rss_mb"] = _peak_rss_mb()
    res["per_step"] = per_step
    res["mean"] = {key: sum(s[key] for s in per_step) / steps for key in per_step[0]}
    ls = stepper.linear_solver
    res["nze"] = int(stepper.system.a.mat.nze)
    if strategy != "fresh":
        res["compact_nze"] = int(ls._mc.nze)
        res.update(_pardiso_stats(ls._inv))
        fac = [s["factorization"] for s in per_step if s["factorized"]]
        kry = [s["solve"] / s["iterations"] for s in per_step if not s["factorized"]]
        if fac and kry:
            res["factor_in_iterations"] = (sum(fac) / len(fac)) / (sum(kry) / len(kry))
    return res


# --------------------------------------------------------------------------------------------- parent
def _run_child(maxh, model, strategy, steps) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--single", repr(maxh), "--models", model,
           "--strategy", strategy, "--steps", str(steps)]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)  # stderr (progress) passes through
    for line in proc.stdout.splitlines():
        if line.startswith(MARK):
            return json.loads(line[len(MARK):])
    raise RuntimeError(f"{model} maxh {maxh} {strategy}: child exited with {proc.returncode}\n{proc.stdout[-2000:]}")


def _source_state() -> dict:
    """Git commit and whether src/ has uncommitted changes (recorded by every child)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = {"commit": "?", "dirty": []}
    try:
        out["commit"] = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True,
                                       text=True).stdout.strip() or "?"
        lines = subprocess.run(["git", "-C", root, "status", "--porcelain", "--", "src"], capture_output=True,
                               text=True).stdout.splitlines()
        out["dirty"] = [ln[3:] for ln in lines if ln.strip()]
    except OSError:
        pass
    return out


def _total(m: dict) -> float:
    return m["step"] + m["diagnostics"]


def _fit_exponent(ns, ts) -> float:
    import numpy as np

    return float(np.polyfit(np.log(ns), np.log(ts), 1)[0]) if len(ns) >= 2 else float("nan")


def report(results: list[dict]) -> None:
    srcs = {(r["source"]["commit"], tuple(r["source"]["dirty"])) for r in results}
    for commit, dirty in srcs:
        print(f"\nsource: commit {commit}" + (f" + uncommitted {', '.join(dirty)}" if dirty else " (clean src)"))
    print(f"threads: {results[0]['threads']} (TaskManager; PARDISO uses as many); case: sphere r = 1 + 0.5 Y_5^3, "
          f"Fig. results parameters, Euler dt = {DT:g}; mean per step over the timed steps "
          f"(fresh {STEPS['fresh']}, reuse {STEPS['reuse']} by default) after a first step")
    hdr = (f"{'model':>5} {'ndofs':>7} {'strategy':>8} {'assembly':>8} {'analysis':>8} {'factor':>7} {'its':>5} "
           f"{'solve':>7} {'substep':>7} {'diagn':>6} {'total':>7} {'ratio':>6} {'1st step':>8} {'peak MB':>7}  goal")
    print("\n" + hdr + "\n" + "-" * len(hdr))
    by = {(r["model"], r["maxh"], r["strategy"]): r for r in results}
    for (model, maxh, strategy), r in sorted(by.items(), key=lambda kv: (kv[0][0], -kv[0][1], kv[0][2])):
        m = r["mean"]
        fresh = by.get((model, maxh, "fresh"))
        ratio = _total(m) / _total(fresh["mean"]) if fresh else float("nan")
        r["ratio"] = ratio
        goal = ""
        if strategy != "fresh" and fresh:
            g = GOAL["small"] if r["ndofs"] < 25_000 else GOAL["large"]
            goal = f"ratio<={g}: {'PASS' if ratio <= g else 'MISS'}"
            if r["ndofs"] > 150_000:
                goal += f", mem<=2.5GB: {'PASS' if r['peak_rss_mb'] <= MEM_GOAL_MB else 'MISS'}"
        print(f"{model:>5} {r['ndofs']:>7} {strategy:>8} {m['assembly']:>8.3f} {m['analysis']:>8.3f} "
              f"{m['factorization']:>7.3f} {m['iterations']:>5.1f} {m['solve']:>7.3f} {m['substeps']:>7.3f} "
              f"{m['diagnostics']:>6.3f} {_total(m):>7.3f} {ratio:>6.2f} {_total(r['first']):>8.2f} "
              f"{r['peak_rss_mb']:>7.0f}  {goal}")
    print("(s per step; its = preconditioner applications per step, 1 = direct; factor = numeric factorisation "
          "averaged over the steps; ratio = total / total of fresh; 1st step includes reuse's one analysis)")

    print("\nreuse: pattern, factorisation, refactorisation cost")
    hdr = (f"{'model':>5} {'ndofs':>7} {'NGSolve nze':>11} {'compact nze':>11} {'zeros %':>7} {'fill nnz':>10} "
           f"{'PARDISO MB':>10} {'factorised steps':>16} {'phase22/iteration':>17}")
    print(hdr + "\n" + "-" * len(hdr))
    for r in results:
        if r["strategy"] == "fresh":
            continue
        nf = f"{sum(s['factorized'] for s in r['per_step'])}/{len(r['per_step'])}"
        print(f"{r['model']:>5} {r['ndofs']:>7} {r['nze']:>11} {r.get('compact_nze', 0):>11} "
              f"{100 * (1 - r.get('compact_nze', 0) / r['nze']):>7.1f} {r.get('factor_nnz', 0):>10} "
              f"{r.get('pardiso_mb', 0):>10.0f} {nf:>16} "
              f"{r.get('factor_in_iterations', float('nan')):>17.1f}")

    print("\ngrowth of the total step in N (fit t ∝ N^k over the sizes run):")
    for model in sorted({r["model"] for r in results}):
        for strategy in VARIANTS:
            rows = sorted((r for r in results if r["model"] == model and r["strategy"] == strategy),
                          key=lambda r: r["ndofs"])
            if len(rows) >= 2:
                k = _fit_exponent([r["ndofs"] for r in rows], [_total(r["mean"]) for r in rows])
                print(f"  {model:>4} {strategy:>6}: k = {k:.2f} over N = {rows[0]['ndofs']} … {rows[-1]['ndofs']}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", help="comma list of maxh (default %s)" % ",".join(map(str, DEFAULT_SIZES)))
    ap.add_argument("--models", default="nsh,lh", help="comma list of nsh, lh (default nsh,lh)")
    ap.add_argument("--steps", type=int, help="timed steps per run (default: fresh 3, reuse 12)")
    ap.add_argument("--variants", default="fresh,reuse",
                    help="comma list of fresh, reuse, reuse-nr (reuse with solver.reproducible = false)")
    ap.add_argument("--quick", action="store_true", help="only the two smallest sizes")
    ap.add_argument("--json", help="also write the raw results to this file")
    ap.add_argument("--single", type=float, help=argparse.SUPPRESS)   # internal: one run in this process
    ap.add_argument("--strategy", help=argparse.SUPPRESS)             # internal
    args = ap.parse_args(argv)
    models = args.models.split(",")
    if not set(models) <= {"nsh", "lh"}:
        ap.error("--models: allowed nsh, lh")
    variants = args.variants.split(",")
    if not set(variants) <= set(VARIANTS):
        ap.error(f"--variants: allowed {', '.join(VARIANTS)}")
    if args.steps is not None and args.steps < 1:
        ap.error("--steps must be >= 1")
    if args.single is not None:
        res = run_single(args.single, models[0], args.strategy, args.steps)
        print(MARK + json.dumps(res), flush=True)
        return 0
    sizes = sorted((float(s) for s in args.sizes.split(",")) if args.sizes else DEFAULT_SIZES, reverse=True)
    if args.quick:
        sizes = sizes[:2]
    t0 = time.perf_counter()
    results = []
    for h in sizes:
        for model in models:
            for strategy in variants:
                print(f"running {model} maxh {h:g} {strategy} in a fresh process ...", file=sys.stderr, flush=True)
                results.append(_run_child(h, model, strategy, args.steps or STEPS[strategy.split("-")[0]]))
                if args.json:   # partial results survive an interrupted run
                    with open(args.json, "w") as fh:
                        json.dump(results, fh, indent=1)
    report(results)
    print(f"\nwall time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
