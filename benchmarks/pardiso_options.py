#!/usr/bin/env python
"""PARDISO options measured on the fluid matrices of consecutive steps: the choices behind solver.strategy =
"reuse" (docs/numerics.md §16).

What it measures
----------------
The paper's experiment (NSH, Fig. results parameters, Euler dt = 1e-3) at one size (default maxh 0.101, about 40k
DOFs): the fluid matrices and right-hand sides of K = 10 steps. For each variant it takes the analysis + numeric
factorisation of matrix 1 (phase 12), a numeric factorisation of matrix 2 with that analysis (phase 22), the fill
and memory, one direct solve (mean of 5) and whether 5 repeated solves are bitwise equal, then GMRES
(tolerance 1e-10, x₀ = 0) preconditioned by the factorisation of matrix 2 on matrices 3 … K: the mean
preconditioner applications, time per application, the largest true relative residual.

Variants: NGSolve's defaults on the full product-space pattern (minimum degree, 16 refinement steps, scaling and
matching: the "fresh" path); the compacted pattern with minimum degree; compacted with METIS (no refinement); the
same without scaling/matching (iparm 10, 12 = 0); with PARDISO's reproducible mode (iparm 33 = threads: the reuse
default); and the reuse default with 1 thread.

How to run
----------
    .venv/bin/python benchmarks/pardiso_options.py                # maxh 0.101 (~40k DOFs)
    .venv/bin/python benchmarks/pardiso_options.py --maxh 0.2     # ~10k DOFs

Expected runtime (2 cores, idle): about 2 min at 40k DOFs (the minimum-degree ordering of the compacted pattern
is the slowest part), 20 s at 10k.
"""
from __future__ import annotations

import argparse
import contextlib
import sys
import time

import numpy as np


def _matrices(maxh: float, steps: int):
    from lipidflow.build import build_model, build_stepper, build_surface
    from step_cost import _config   # this folder is on sys.path when a script here runs

    cfg = _config("nsh", maxh, "fresh")
    st = build_stepper(cfg, build_model(cfg), build_surface(cfg))
    st.initialize()
    mats, rhss = [], []
    for _ in range(steps):
        st.step()
        mats.append(np.array(st.system.a.mat.AsVector().FV().NumPy()))
        rhss.append(np.array(st.system.f.vec.FV().NumPy()))
    return st.system.a.mat, mats, rhss


def measure(label, mat, src, mats, rhss, flags, threads: int | None = None) -> dict:
    import ngsolve as ngs
    from ngsolve.krylovspace import GMRESSolver
    from pyngcore import Flags

    from step_cost import _pardiso_stats

    mat.inverse_flags = Flags(flags)
    vals = mat.AsVector().FV().NumPy()

    def set_vals(k):
        vals[:] = mats[k] if src is None else mats[k][src]

    b, x, r = mat.CreateColVector(), mat.CreateColVector(), mat.CreateColVector()
    out = {"variant": label}
    # outside a TaskManager NGSolve runs PARDISO (and the products) with 1 thread
    with (contextlib.nullcontext() if threads == 1 else ngs.TaskManager()):
        set_vals(0)
        t0 = time.perf_counter()
        inv = mat.Inverse(inverse="pardiso")
        out["phase12"] = time.perf_counter() - t0
        set_vals(1)
        t0 = time.perf_counter()
        inv.Update()
        out["phase22"] = time.perf_counter() - t0
        ps = _pardiso_stats(inv)
        out["fill"], out["mb"], out["perturbed"] = ps["factor_nnz"], ps["pardiso_mb"], ps["perturbed_pivots"]
        b.FV().NumPy()[:] = rhss[1]
        sols = []
        t0 = time.perf_counter()
        for _ in range(5):
            x.data = inv * b
            sols.append(np.array(x.FV().NumPy()))
        out["solve"] = (time.perf_counter() - t0) / 5
        out["deterministic"] = all(np.array_equal(sols[0], s) for s in sols[1:])
        its, tg, res = [], 0.0, 0.0
        for k in range(2, len(mats)):
            set_vals(k)
            b.FV().NumPy()[:] = rhss[k]
            x[:] = 0.0
            g = GMRESSolver(mat=mat, pre=inv, tol=1e-10, maxiter=100, printrates=False)
            t0 = time.perf_counter()
            g.Solve(rhs=b, sol=x)
            tg += time.perf_counter() - t0
            its.append(g.iterations)
            r.data = b - mat * x
            res = max(res, ngs.Norm(r) / ngs.Norm(b))
        out["its"], out["t_per_it"], out["residual"] = float(np.mean(its)), tg / sum(its), res
    del inv
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--maxh", type=float, default=0.101)
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args(argv)
    import ngsolve as ngs

    from lipidflow.timestepping.linsolve import compact_matrix

    mat, mats, rhss = _matrices(args.maxh, args.steps)
    mask = mats[0] != 0.0
    mc, src = compact_matrix(mat, mask)
    with ngs.TaskManager():
        nthreads = ngs.GetNumThreads()
    base = {"ordering": "metis", "refinement": 0}
    rows = [measure("full pattern, NGSolve defaults (fresh)", mat, None, mats, rhss, {}),
            measure("compact, minimum degree, no refinement", mc, src, mats, rhss, {"refinement": 0}),
            measure("compact, METIS, no refinement", mc, src, mats, rhss, base),
            measure("  ... without scaling/matching", mc, src, mats, rhss, {**base, "iparm10": 0, "iparm12": 0}),
            measure("  ... reproducible mode (reuse default)", mc, src, mats, rhss, {**base, "iparm33": nthreads}),
            measure("  ... reproducible mode, 1 thread", mc, src, mats, rhss, {**base, "iparm33": 1}, threads=1)]
    print(f"\nNSH paper case, maxh {args.maxh:g}: {mat.height} DOFs, NGSolve nze {mat.nze}, compact nze {mc.nze} "
          f"({100 * (1 - mc.nze / mat.nze):.1f} % zeros dropped); {nthreads} threads; GMRES over {args.steps - 2} "
          "matrices with the factorisation of the previous-but-one step's")
    hdr = (f"{'variant':<42} {'phase12 s':>9} {'phase22 s':>9} {'fill nnz':>10} {'MB':>5} {'pert':>4} "
           f"{'solve s':>8} {'bitwise':>7} {'its':>5} {'s/it':>7} {'max resid':>9}")
    print(hdr + "\n" + "-" * len(hdr))
    for r in rows:
        print(f"{r['variant']:<42} {r['phase12']:>9.3f} {r['phase22']:>9.3f} {r['fill']:>10} {r['mb']:>5.0f} "
              f"{r['perturbed']:>4} {r['solve']:>8.4f} {str(r['deterministic']):>7} {r['its']:>5.1f} "
              f"{r['t_per_it']:>7.4f} {r['residual']:>9.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
