"""The linear-solver strategies give the same answer (issue 11; docs/numerics.md §16).

    python validation/solver_strategies.py            # maxh 0.2, t ≤ 1: four runs × {fresh, reuse}
    python validation/solver_strategies.py --maxh 0.3 --t-end 0.3

The paper experiment (Fig. results parameters, sphere r = 1 + 0.5 Y_5^3) with solver.strategy = "fresh" (a new
factorisation per step, NGSolve's PARDISO defaults) and "reuse" (the default: compacted pattern, one analysis,
GMRES with the last factorisation): NSH (H0 = 0), LH and BE with fixed-τ BDF2 (τ = 5e-3), NSH with the paper's
Euler scheme (τ = 5e-3), and NSH with the default adaptive BDF2 (tol 1e-3). For each pair it reports the largest
relative difference of U_H over all steps (fixed τ: step by step; adaptive: also whether the two runs took the
same steps), the largest relative difference of every other energy.csv column, the wall times and their ratio,
and the solver counts of the reuse run. Writes ``validation/solver_strategies.md`` (atomically).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import lipidflow
from lipidflow.io.files import atomic_write_text

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from time_accuracy import paper_config  # noqa: E402  (the same cases as the time-accuracy study)

CASES = (("nsh", "bdf2", {"dt": 5e-3}), ("lh", "bdf2", {"dt": 5e-3}), ("be", "bdf2", {"dt": 5e-3}),
         ("nsh", "euler", {"dt": 5e-3}), ("nsh", "bdf2", {"dt": 1e-3, "adaptive": True, "tol": 1e-3, "dt_max": 0.05}))
SKIP = {"step", "t", "dt"}


def one_run(model, scheme, maxh, t_end, strategy, time_keys):
    cfg = paper_config(model, scheme, maxh, t_end=t_end, **time_keys)
    cfg["solver"] = {"strategy": strategy}
    sim = lipidflow.build_simulation(lipidflow.parse_config(cfg))
    rows = [dict(sim.row)]
    sim.add_callback(lambda s: rows.append(dict(s.row)))
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    cols = [c for c in rows[0] if c not in SKIP and isinstance(rows[0][c], (int, float))]
    data = {c: np.array([float(r[c]) for r in rows]) for c in cols + ["t"]}
    return data, wall, sim.summary_items().get("linear_solver", {})


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| / max |b| (a column's scale: some columns pass through 0)."""
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a - b)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maxh", type=float, default=0.2)
    ap.add_argument("--t-end", type=float, default=1.0)
    args = ap.parse_args(argv)
    lines = [f"# Solver strategies: fresh vs reuse, paper experiment at maxh {args.maxh:g}, t ≤ {args.t_end:g}", "",
             "`python validation/solver_strategies.py` (issue 11). ΔU_H = max over steps of |U_H,reuse − "
             "U_H,fresh| / max U_H,fresh, step by step (the adaptive runs: if both took the same steps to 1e-8 "
             "relative in t, else at the fresh run's times by interpolation). 'worst other column': the largest such difference over "
             "the other energy.csv columns (energy_residual and area_drift are differences of nearly equal "
             "numbers, so their relative differences are larger).", "",
             "| model | scheme | steps fresh / reuse | ΔU_H | worst other column | wall fresh s | wall reuse s "
             "| reuse/fresh | factorisations / analyses / GMRES applications (reuse) |",
             "|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    for model, scheme, keys in CASES:
        fresh, wf, _ = one_run(model, scheme, args.maxh, args.t_end, "fresh", keys)
        reuse, wr, ls = one_run(model, scheme, args.maxh, args.t_end, "reuse", keys)
        # the adaptive runs' step sizes come from estimates that differ at the solver tolerance
        same_steps = len(fresh["t"]) == len(reuse["t"]) and np.allclose(fresh["t"], reuse["t"], rtol=1e-8, atol=0)
        if same_steps:
            du = rel_diff(reuse["U_H"], fresh["U_H"])
            others = {c: rel_diff(reuse[c], fresh[c]) for c in fresh if c not in ("U_H", "t")}
        else:
            du = rel_diff(np.interp(fresh["t"], reuse["t"], reuse["U_H"]), fresh["U_H"])
            others = {}
        worst = max(others.items(), key=lambda kv: kv[1]) if others else ("(steps differ)", float("nan"))
        label = scheme + (" adaptive" if keys.get("adaptive") else f" τ={keys['dt']:g}")
        steps = f"{len(fresh['t']) - 1} / {len(reuse['t']) - 1}" + ("" if same_steps else " (different steps)")
        lines.append(f"| {model} | {label} | {steps} | {du:.1e} | {worst[0]} {worst[1]:.1e} | {wf:.0f} | {wr:.0f} "
                     f"| {wr / wf:.2f} | {ls.get('factorizations', 0)} / {ls.get('analyses', 0)} / "
                     f"{ls.get('krylov_iterations', 0)} |")
        print(lines[-1], flush=True)
    atomic_write_text(HERE / "solver_strategies.md", "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
