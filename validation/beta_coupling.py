"""Which second-order coupling of the β equation to the fluid step (issue 10; docs/numerics.md §15.2): β first on the
extrapolated surface Γ̃ with w̃, H̃ (B0; the default, ``fields_first=True``) or the fluid with the extrapolated β̃ and
then β on Γ^{n+1} (B5; ``fields_first=False``). LH model of the paper experiment (l = 5, m = 3, A = 0.5) on a coarse
mesh, fixed τ; error = max over t = 0.1, 0.2, 0.3 of |ΔU_H|/U_H and of the change of the β deviation
‖β − 2/3‖_L²/√A, against the default coupling at τ_ref (both couplings are consistent: one τ → 0 limit).

    python validation/beta_coupling.py        # writes validation/beta_coupling.md
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import ngsolve as ngs

import lipidflow
import lipidflow.build as build
from lipidflow.io.files import atomic_write_text
from lipidflow.timestepping.bdf2 import BDF2Stepper

HERE = Path(__file__).resolve().parent
MAXH, T, TIMES = 0.45, 0.3, (0.1, 0.2, 0.3)
TAUS, TAU_REF = (1e-2, 5e-3, 2.5e-3), 6.25e-4


def run(tau: float, fields_first: bool):
    orig = build.BDF2Stepper

    class Stepper(BDF2Stepper):
        def __init__(self, *a, **k):
            super().__init__(*a, fields_first=fields_first, **k)

    build.BDF2Stepper = Stepper
    try:
        cfg = lipidflow.parse_config({
            "surface": {"shape": "sphere", "maxh": MAXH, "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
            "model": {"name": "lh", "kappa": 0.2, "kappa_bar": 0.2, "H0": -1.77, "L": 0.1, "varpi": 1.0},
            "time": {"scheme": "bdf2", "dt": tau, "t_end": T}})
        sim = lipidflow.build_simulation(cfg)
    finally:
        build.BDF2Stepper = orig
    out = []
    beta = sim.stepper.state.fields["beta"]
    s = sim.surface

    def rec(sim_):
        t = sim_.clock.t
        if any(abs(t - x) < 1e-9 for x in TIMES):
            out.append((sim_.diagnostics["U_H"], np.sqrt(s.integrate((beta - 2 / 3) ** 2) / s.area())))

    sim.add_callback(rec)
    t0 = time.perf_counter()
    sim.run()
    return np.array(out), time.perf_counter() - t0


def main() -> int:
    ref, _ = run(TAU_REF, True)
    lines = ["## β coupling of the BDF2 step: (B0) β first on Γ̃ vs (B5) β after the fluid on Γ^{n+1}", "",
             f"LH, paper experiment, maxh {MAXH}, fixed τ, t ≤ {T}. Columns: max over t = 0.1, 0.2, 0.3 of the relative "
             "error of U_H and of ‖β − 2/3‖_L²/√A (the β deviation), against (B0) at τ = "
             f"{TAU_REF:g}. EOC fitted over the three τ.", "",
             "| coupling | τ | wall s | error U_H | error β dev. |", "|---|---|---|---|---|"]
    for ff in (True, False):
        errs = []
        for tau in TAUS:
            a, wall = run(tau, ff)
            e = np.abs(a - ref).max(axis=0) / np.abs(ref).max(axis=0)
            errs.append(e)
            lines.append(f"| {'B0 (fields first)' if ff else 'B5 (fields after)'} | {tau:g} | {wall:.0f} | "
                         f"{e[0]:.3g} | {e[1]:.3g} |")
            print(lines[-1], flush=True)
        errs = np.array(errs)
        rates = [-np.polyfit(np.arange(3), np.log2(errs[:, k]), 1)[0] for k in (0, 1)]
        lines.append(f"| EOC | | | **{rates[0]:.2f}** | **{rates[1]:.2f}** |")
    text = "\n".join(lines) + "\n"
    atomic_write_text(HERE / "beta_coupling.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
