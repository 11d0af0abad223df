#!/usr/bin/env python
"""Where the assembly of one step goes: per integrator of the fluid system, the right-hand side, the β-step, the
diagnostics, and the effect of ``Compile(realcompile=True)`` and of the quadrature degree.

What it measures
----------------
The paper's experiment (Fig. results parameters, sphere r = 1 + 0.5 Y_5^3) for NSH and LH at one mesh size
(default maxh 0.101, about 40k DOFs), after 2 Euler steps (dt = 1e-3):

* the time of ``a.Assemble()`` of the fluid system, and of each of its integrators assembled alone (the sum
  exceeds the whole by the per-form overhead: pattern, zeroing, the sparse insertion of every element matrix);
* ``f.Assemble()``, the β-step's assembly and solve, ``dissipation_rate()``, the diagnostics (``evaluate``);
* ``--realcompile``: every integrand compiled to C++ (``Compile(realcompile=True, wait=True)``), with the one-time
  compile cost; ``--orders 4,5,6,8``: the fluid system assembled with those quadrature degrees, and the relative
  change of U_H after 5 steps against degree 8 (the accuracy side of the degree).

How to run
----------
    .venv/bin/python benchmarks/assembly_profile.py                      # NSH and LH, maxh 0.101
    .venv/bin/python benchmarks/assembly_profile.py --maxh 0.2 --realcompile --orders 4,5,6,8

Expected runtime (2 cores): about 1 min; --realcompile adds the C++ compilation (about 1 min per model), --orders
about 1 min per degree.
"""
from __future__ import annotations

import argparse
import sys
import time


def _best(fn, repeat=3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _stepper(model: str, maxh: float, steps: int = 2, solver: str = "reuse"):
    """The benchmark case of step_cost.py, initialised and advanced ``steps`` Euler steps."""
    from lipidflow.build import build_model, build_stepper, build_surface
    from step_cost import _config   # this folder is on sys.path when a script here runs

    cfg = _config(model, maxh, solver)
    st = build_stepper(cfg, build_model(cfg), build_surface(cfg))
    st.initialize()
    for _ in range(steps):
        st.step()
    return st


def _per_integrator(form, make, names) -> list:
    """(time, index, name) of each integrator of ``form`` assembled alone in a new form ``make()``."""
    rows = []
    for k, integ in enumerate(form.integrators):
        alone = make()
        alone += integ
        rows.append((_best(alone.Assemble), k, names[k]))
    return rows


def profile(model: str, maxh: float) -> None:
    import ngsolve as ngs

    from lipidflow.diagnostics import energies

    st = _stepper(model, maxh)
    sysm = st.system
    print(f"\n{model.upper()}, maxh {maxh:g}: {st.fes.ndof} DOFs, {len(list(sysm.a.integrators))} integrators")
    with ngs.TaskManager():
        whole = _best(sysm.a.Assemble)
        rows = _per_integrator(sysm.a, lambda: ngs.BilinearForm(st.fes), sysm.term_names)
        f = _best(sysm.f.Assemble)
        frows = _per_integrator(sysm.f, lambda: ngs.LinearForm(st.fes), sysm.rhs_term_names)
        sub = [(_best(lambda s=s: (s.a.Assemble(), s.f.Assemble())), s.spec.name) for s in st.substeps]
    diss = _best(sysm.dissipation_rate)
    gauss = _best(st.gauss.update) if st.gauss is not None else 0.0
    diag = _best(lambda: energies.evaluate(st.model, st.surface, st.state))
    print(f"  a.Assemble() {whole:.3f} s; integrators alone (sum {sum(r[0] for r in rows):.3f} s):")
    for t, k, name in sorted(rows, reverse=True):
        print(f"    {t:7.3f} s  #{k:<2} {name}")
    print(f"  f.Assemble() {f:.3f} s; integrators alone:")
    for t, k, name in sorted(frows, reverse=True):
        print(f"    {t:7.3f} s  #{k:<2} {name}")
    print("  β-step assembly " + ", ".join(f"{n} {t:.3f} s" for t, n in sub)
          + f"; K_h update {gauss:.3f} s; dissipation_rate {diss:.3f} s; diagnostics {diag:.3f} s")


def realcompile(model: str, maxh: float) -> None:
    import ngsolve as ngs

    from lipidflow.timestepping.fluid import FluidSystem

    st = _stepper(model, maxh)
    with ngs.TaskManager():
        base = (_best(st.system.a.Assemble), _best(st.system.f.Assemble))
    FluidSystem.compile_flags = {"realcompile": True, "wait": True}
    t0 = time.perf_counter()
    try:
        st = _stepper(model, maxh, steps=0)
    finally:
        FluidSystem.compile_flags = {}
    compile_s = time.perf_counter() - t0
    with ngs.TaskManager():
        fast = (_best(st.system.a.Assemble), _best(st.system.f.Assemble))
    print(f"\n{model.upper()} realcompile: a.Assemble() {base[0]:.3f} s -> {fast[0]:.3f} s "
          f"({fast[0] / base[0]:.2f}x), f.Assemble() {base[1]:.3f} s -> {fast[1]:.3f} s; set-up with the C++ "
          f"compilation {compile_s:.0f} s")


def orders(model: str, maxh: float, degrees: list[int]) -> None:
    from lipidflow.discretization import quadrature
    from lipidflow.diagnostics import energies

    import ngsolve as ngs

    out = {}
    for q in degrees:
        quadrature.SYSTEM = q   # read when the forms are built
        st = _stepper(model, maxh, steps=5)
        with ngs.TaskManager():
            t = _best(st.system.a.Assemble)
        out[q] = (t, energies.evaluate(st.model, st.surface, st.state)["U_H"])
    ref = out[max(degrees)][1]
    print(f"\n{model.upper()} quadrature degree of the system (5 Euler steps, dt 1e-3, maxh {maxh:g}):")
    for q, (t, uh) in sorted(out.items()):
        print(f"  degree {q}: a.Assemble() {t:.3f} s, U_H {uh:.10f}, relative change vs degree {max(degrees)}: "
              f"{abs(uh - ref) / ref:.1e}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--maxh", type=float, default=0.101)
    ap.add_argument("--models", default="nsh,lh")
    ap.add_argument("--realcompile", action="store_true")
    ap.add_argument("--orders", help="comma list of quadrature degrees to compare, e.g. 4,5,6,8")
    args = ap.parse_args(argv)
    for model in args.models.split(","):
        profile(model, args.maxh)
        if args.realcompile:
            realcompile(model, args.maxh)
        if args.orders:
            orders(model, args.maxh, [int(q) for q in args.orders.split(",")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
