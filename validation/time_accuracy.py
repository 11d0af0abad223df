"""Order in τ of the time schemes and accuracy per cost of the adaptive one (issue 10; docs/numerics.md §15).

    python validation/time_accuracy.py mode      # (a) l = 2 mode of the unit sphere, ρ = 0 and ρ = 1
    python validation/time_accuracy.py paper     # (b) U_H(t) of the paper experiment, NSH and LH, maxh 0.3
    python validation/time_accuracy.py adaptive  # (c) adaptive BDF2 vs fixed-τ Euler on the paper experiment
    python validation/time_accuracy.py all

Each part prints a Markdown table and writes it (atomically) to ``validation/time_accuracy_<part>.md``. Fixed-τ
errors are against a reference of the same scheme family computed with a much smaller τ on the same mesh (the time
error); part (a) also compares the fitted decay rate and frequency with the analytic ones of docs/numerics.md §12
(that difference includes the space error of the coarse mesh). The EOC is the slope of a least-squares fit of
log₂(error) against the refinement level.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import ngsolve as ngs
from scipy.optimize import curve_fit

import lipidflow
from lipidflow.geometry.harmonics import real_harmonic_cf
from lipidflow.io.files import atomic_write_text
from lipidflow.paper.metrics import crossing_time

HERE = Path(__file__).resolve().parent


def eoc(errors) -> float:
    e = np.asarray(errors, float)
    return float(-np.polyfit(np.arange(len(e)), np.log2(e), 1)[0])


def fmt(x: float) -> str:
    return f"{x:.3g}"


# ---------------------------------------------------------------------------------------------- (a) l = 2 mode
KAPPA, UPS = 0.2, 1.0


def analytic_mode(l: int, R: float, rho: float) -> tuple[float, float]:
    """(σ, ω) of δ ∝ e^{(σ ± iω)t} for m δ'' + c δ' + k δ = 0 (docs/numerics.md §12)."""
    m = rho * (1 + 4 / (l * (l + 1)))
    c = 4 * UPS * (l - 1) * (l + 2) / (l * (l + 1) * R**2)
    k = KAPPA * (l - 1) * l * (l + 1) * (l + 2) / R**4
    if m == 0:
        return -k / c, 0.0
    disc = c * c - 4 * m * k
    if disc >= 0:
        return (-c + math.sqrt(disc)) / (2 * m), 0.0
    return -c / (2 * m), math.sqrt(-disc) / (2 * m)


def mode_run(scheme: str, rho: float, tau: float, T: float, sample: float, maxh: float = 0.45, amp: float = 0.05):
    cfg = lipidflow.parse_config({
        "surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 2, "m": 0, "amplitude": amp}]},
        "model": {"name": "nsh", "rho": rho, "kappa": KAPPA, "upsilon": UPS},
        "time": {"dt": tau, "t_end": T, "scheme": scheme}})
    sim = lipidflow.build_simulation(cfg)
    s = sim.surface
    X = s.position
    r = ngs.Norm(X)
    Y = real_harmonic_cf(2, 0, X / r)
    rec = []

    def amplitude(sim_):
        R = math.sqrt(sim_.state.A0 / (4 * math.pi))
        rec.append((sim_.clock.t, s.integrate((r - R) * Y) / s.integrate(Y * Y)))

    amplitude(sim)
    sim.add_callback(amplitude, lipidflow.TimeInterval(sample))
    t0 = time.perf_counter()
    sim.run()
    return np.array(rec), time.perf_counter() - t0, math.sqrt(sim.state.A0 / (4 * math.pi))


def fit_mode(rec: np.ndarray, rho: float, t_min: float) -> tuple[float, float]:
    t, a = rec[:, 0], rec[:, 1]
    sel = t >= t_min
    t, a = t[sel], a[sel]
    if rho == 0:
        p, _ = curve_fit(lambda t, A, s, c: A * np.exp(s * t) + c, t, a, p0=(a[0], -1.8, 0.0), maxfev=20000)
        return float(p[1]), 0.0
    p, _ = curve_fit(lambda t, A, s, w, ph, c: A * np.exp(s * t) * np.cos(w * t + ph) + c, t, a,
                     p0=(a[0], -0.6, 1.2, 0.0, 0.0), maxfev=20000)
    return float(p[1]), abs(float(p[2]))


def part_mode(quick: bool, models=None) -> str:
    lines = ["## (a) l = 2 mode of the unit sphere (NSH, κ = 0.2, υ = 1, amplitude 0.05, maxh 0.45)", "",
             "a(t) = ∫(|X| − R₀) Y₂₀ / ∫Y₂₀², sampled every 0.04. Errors against the same scheme with τ/4 of the "
             "smallest τ (the schemes move the mesh differently, so their τ → 0 limits differ by a space error); "
             "σ, ω fitted to a(t) = A e^{σt} cos(ωt + φ) + c (ρ = 1) or A e^{σt} + c (ρ = 0) on t ≥ t_min.", ""]
    for rho, T, t_min in ((0.0, 2.0, 0.3), (1.0, 6.0, 0.5)):
        taus = [0.04, 0.02, 0.01] if not quick else [0.04, 0.02]
        tau_ref = taus[-1] / 4
        sample = 0.04
        R = None
        block = []
        for scheme in ("euler", "bdf2"):
            ref, wall_ref, R = mode_run(scheme, rho, tau_ref, T, sample)
            sig_ref, om_ref = fit_mode(ref, rho, t_min)
            rows = []
            for tau in taus:
                rec, wall, _ = mode_run(scheme, rho, tau, T, sample)
                n = min(len(rec), len(ref))
                err_a = float(np.abs(rec[:n, 1] - ref[:n, 1]).max())
                sig, om = fit_mode(rec, rho, t_min)
                rows.append((tau, int(round(T / tau)), wall, err_a, abs(sig - sig_ref), abs(om - om_ref)))
            rates = [eoc([r[k] for r in rows]) if all(r[k] > 0 for r in rows) else float("nan") for k in (3, 4, 5)]
            for i, (tau, n, wall, a, ds, dw) in enumerate(rows):
                last = i == len(rows) - 1
                cells = [scheme, f"{tau:g}", str(n), f"{wall:.0f}", fmt(a), f"**{rates[0]:.2f}**" if last else "",
                         fmt(ds), f"**{rates[1]:.2f}**" if last else ""]
                if rho:
                    cells += [fmt(dw), f"**{rates[2]:.2f}**" if last else ""]
                block.append("| " + " | ".join(cells) + " |")
                print(block[-1], flush=True)
            block.append(f"| {scheme} reference τ = {tau_ref:g} | | | {wall_ref:.0f} | | | σ = {sig_ref:.4f} | |" +
                         (f" ω = {om_ref:.4f} | |" if rho else ""))
        sig_ex, om_ex = analytic_mode(2, R, rho)
        lines += [f"### ρ = {rho:g}: t ∈ [0, {T:g}], fit window t ≥ {t_min:g}", "",
                  f"Analytic (docs/numerics.md §12, R = {R:.4f}): σ = {sig_ex:.4f}" +
                  (f", ω = {om_ex:.4f}" if rho else "") + " (the references differ from it by the space error of "
                  "maxh 0.45).", "",
                  "| scheme | τ | steps | wall s | max_t |a − a_ref| | EOC | |σ − σ_ref| | EOC |" +
                  (" |ω − ω_ref| | EOC |" if rho else ""),
                  "|---|---|---|---|---|---|---|---|" + ("---|---|" if rho else ""), *block, ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- (b) paper U_H(t)
PAPER_TIMES = (0.1, 0.2, 0.3, 0.5)


def paper_config(model: str, scheme: str, maxh: float, **time_keys) -> dict:
    models = {"nsh": {"name": "nsh", "kappa": 0.2, "H0": 0.0},
              "nsh_asym": {"name": "nsh", "kappa": 0.2, "H0": -1.77},
              "lh": {"name": "lh", "kappa": 0.2, "kappa_bar": 0.2, "H0": -1.77, "L": 0.1, "varpi": 1.0},
              "be": {"name": "be", "L": 0.1, "a": 0.0, "b": -27.0, "c": 13.5}}
    return {"surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
            "model": models[model], "time": {"scheme": scheme, **time_keys}}


def paper_run(model: str, scheme: str, maxh: float, times=PAPER_TIMES, **time_keys):
    cfg = lipidflow.parse_config(paper_config(model, scheme, maxh, t_end=max(times), **time_keys))
    sim = lipidflow.build_simulation(cfg)
    hist = [(0.0, sim.diagnostics["U_H"])]
    sim.add_callback(lambda s: hist.append((s.clock.t, s.diagnostics["U_H"])))
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    h = np.array(hist)
    items = sim.summary_items()
    return np.interp(times, h[:, 0], h[:, 1]), h, wall, sim.clock.step, items.get("rejected_steps", 0)


def part_paper(quick: bool, models=("nsh", "lh")) -> str:
    maxh = 0.3
    taus = [0.02, 0.01, 0.005] if quick else [0.02, 0.01, 0.005, 0.0025]
    tau_ref = 0.00125 if quick else 0.000625
    lines = [f"## (b) paper experiment, maxh {maxh}: U_H at t = {', '.join(map(str, PAPER_TIMES))}", "",
             f"Reference: the same scheme with τ = {tau_ref:g} (the schemes move the mesh differently, §15.1, so "
             "their τ → 0 limits differ by a space error; the last row of each model gives that difference). "
             "Error = max over the four times of |U_H − U_H,ref|/U_H,ref.", "",
             "| model | scheme | τ | steps | wall s | error | EOC |", "|---|---|---|---|---|---|---|"]
    for model in models:
        refs = {}
        for scheme in ("euler", "bdf2"):
            ref = refs[scheme] = paper_run(model, scheme, maxh, dt=tau_ref)[0]
            errs = []
            for tau in taus:
                U, _, wall, steps, _ = paper_run(model, scheme, maxh, dt=tau)
                errs.append(float(np.max(np.abs(U - ref) / ref)))
                lines.append(f"| {model} | {scheme} | {tau:g} | {steps} | {wall:.0f} | {fmt(errs[-1])} | |")
                print(lines[-1], flush=True)
            lines[-1] = lines[-1][:-3] + f"| **{eoc(errs):.2f}** |"
        diff = float(np.max(np.abs(refs["euler"] - refs["bdf2"]) / refs["bdf2"]))
        lines.append(f"| {model} | euler − bdf2 references | {tau_ref:g} | | | {fmt(diff)} | |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- (c) adaptive
LEVELS = (17.0, 11.5, 10.0)


def _answer(h: np.ndarray, times) -> np.ndarray:
    """U_H at ``times`` and the crossing times t(17), t(11.5), t(10) (linear interpolation between steps)."""
    U = np.interp(times, h[:, 0], h[:, 1])
    tc = [crossing_time(h[:, 0], h[:, 1], lv) for lv in LEVELS]
    return np.concatenate([U, [np.nan if x is None else x for x in tc]])


def part_adaptive(quick: bool, models=None) -> str:
    maxh, T = 0.3, 1.0
    times = tuple(np.round(np.arange(0.1, T + 1e-9, 0.1), 10))
    lines = [f"## (c) adaptive BDF2 against fixed-τ Euler, paper experiment, maxh {maxh}, t ≤ {T:g}", "",
             "The answer A = (U_H(0.1), …, U_H(1), t(17), t(11.5), t(10)); error = max relative deviation over "
             "these 13 numbers from the scheme's own τ → 0 limit on this mesh: Richardson extrapolation of fixed-τ "
             "runs, BDF2 (order 2) from τ = 2.5e-3 and 1.25e-3, Euler (order 1) from τ = 2.5e-3 and 1.25e-3. "
             "First step of the adaptive runs: 1e-3, dt_max 0.05.", "",
             "| model | scheme | tol / τ | steps (accepted + rejected) | wall s | error |", "|---|---|---|---|---|---|"]
    models = models or (("nsh", "lh") if quick else ("nsh", "nsh_asym", "be", "lh"))
    for model in models:
        a1 = _answer(paper_run(model, "bdf2", maxh, times, dt=2.5e-3)[1], times)
        a2 = _answer(paper_run(model, "bdf2", maxh, times, dt=1.25e-3)[1], times)
        ref = (4 * a2 - a1) / 3
        for tol in (1e-3, 3e-4, 1e-4):
            _, h, wall, steps, rej = paper_run(model, "bdf2", maxh, times, dt=1e-3, adaptive=True, tol=tol,
                                               dt_max=0.05)
            err = float(np.nanmax(np.abs(_answer(h, times) - ref) / ref))
            lines.append(f"| {model} | bdf2 adaptive | {tol:g} | {steps} + {rej} | {wall:.0f} | {fmt(err)} |")
            print(lines[-1], flush=True)
        euler = {}
        for tau in (1e-2, 5e-3, 2.5e-3, 1.25e-3):
            _, h, wall, steps, _ = paper_run(model, "euler", maxh, times, dt=tau)
            euler[tau] = (_answer(h, times), steps, wall)
        ref_e = 2 * euler[1.25e-3][0] - euler[2.5e-3][0]
        for tau, (a, steps, wall) in euler.items():
            err = float(np.nanmax(np.abs(a - ref_e) / ref_e))
            lines.append(f"| {model} | euler | {tau:g} | {steps} | {wall:.0f} | {fmt(err)} |")
            print(lines[-1], flush=True)
        diff = float(np.nanmax(np.abs(ref_e - ref) / ref))
        lines.append(f"| {model} | Euler limit − BDF2 limit (space error of the mesh motion) | | | | {fmt(diff)} |")
    return "\n".join(lines)


PARTS = {"mode": part_mode, "paper": part_paper, "adaptive": part_adaptive}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=[*PARTS, "all"])
    ap.add_argument("--quick", action="store_true", help="fewer τ values / models (a smoke run)")
    ap.add_argument("--models", help="comma-separated subset (paper, adaptive): nsh, nsh_asym, be, lh")
    args = ap.parse_args(argv)
    for name in (PARTS if args.part == "all" else [args.part]):
        t0 = time.perf_counter()
        models = tuple(args.models.split(",")) if args.models else None
        text = PARTS[name](args.quick, *([models] if models else [])) + \
            f"\n\n(wall time of this part: {time.perf_counter() - t0:.0f} s)\n"
        suffix = f"_{'_'.join(models)}" if models else ""
        if not args.quick:
            atomic_write_text(HERE / f"time_accuracy_{name}{suffix}.md", text)
        print(text, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
