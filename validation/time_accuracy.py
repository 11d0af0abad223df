"""Order in τ of the time schemes and accuracy per cost of the adaptive one (issue 10; docs/numerics.md §15).

    python validation/time_accuracy.py mode      # (a) l = 2 mode of the unit sphere, ρ = 0 and ρ = 1
    python validation/time_accuracy.py paper     # (b) U_H(t) of the paper experiment, NSH and LH, maxh 0.3
    python validation/time_accuracy.py adaptive  # (c) adaptive BDF2 vs fixed-τ Euler on the paper experiment
    python validation/time_accuracy.py fixed     # only the fixed-τ runs of (c), cached in runs/ (run it beside)
    python validation/time_accuracy.py motions   # (e) every scheme × mesh motion: τ → 0 limits, orders (issue 21)
    python validation/time_accuracy.py defaults  # (f), (g) the default adaptive runs against (e); maxh 0.5 … 0.2
    python validation/time_accuracy.py residual  # (h) the energy residual of the runs of (e) (no new runs)
    python validation/time_accuracy.py l2        # (i) l = 2 relaxation with the defaults against theory
    python validation/time_accuracy.py startup   # (j) the initial layer: BDF2 with and without the graded start
    python validation/time_accuracy.py reparametrize   # (k) mesh.reparametrize_dt: orders, defaults, maxh 0.5
    python validation/time_accuracy.py agreement # (l) Euler's limit from smaller τ against BDF2's (NSH, area)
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


def mode_run(scheme: str | None, rho: float, tau: float | None, T: float, sample: float, maxh: float = 0.45,
             amp: float = 0.05, motion: str | None = None):
    """The l = 2 mode with ``scheme`` at fixed τ, or with the defaults (adaptive BDF2) for scheme = None."""
    time_keys = {"t_end": T} if scheme is None else {"dt": tau, "t_end": T, "scheme": scheme, "adaptive": False}
    cfg = lipidflow.parse_config({
        "surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 2, "m": 0, "amplitude": amp}]},
        "model": {"name": "nsh", "rho": rho, "kappa": KAPPA, "upsilon": UPS},
        "time": time_keys, **({"mesh": {"motion": motion}} if motion else {})})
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
    cfg = {"surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
           "model": models[model], "time": {"scheme": scheme, **time_keys}}
    if time_keys.get("adaptive"):   # (c) was measured with the per-step area rule, not the adaptive default T_A = 0.02
        cfg["constraints"] = {"area_relaxation_time": 0.0}
    return cfg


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
CACHE = HERE.parent / "runs" / "time_accuracy_cache"


def _answer(h: np.ndarray, times) -> np.ndarray:
    """U_H at ``times`` and the crossing times t(17), t(11.5), t(10), read off a cubic spline through the step
    history (linear interpolation would add an O(τ²) error of its own where the adaptive steps are long)."""
    from scipy.interpolate import CubicSpline
    from scipy.optimize import brentq

    t, u = h[:, 0], h[:, 1]
    keep = np.concatenate([[True], np.diff(t) > 1e-14])
    t, u = t[keep], u[keep]
    sp = CubicSpline(t, u)
    tc = []
    for lv in LEVELS:
        below = np.flatnonzero(u <= lv)
        if not len(below):
            tc.append(np.nan)
            continue
        n = below[0]
        tc.append(float(t[0]) if n == 0 else brentq(lambda x: float(sp(x)) - lv, t[n - 1], t[n]))
    return np.concatenate([sp(np.asarray(times)), tc])


def _cache_file(model: str, scheme: str, maxh: float, dt: float, T: float, **time_keys) -> Path:
    extra = "".join(f"_{k}{v:g}" if isinstance(v, float) else f"_{k}{v}" for k, v in sorted(time_keys.items()))
    return CACHE / f"{model}_{scheme}_h{maxh:g}_dt{dt:g}_T{T:g}{extra}.npz"


def cached_run(model: str, scheme: str, maxh: float, times, dt: float, **time_keys):
    """A paper run, cached in runs/time_accuracy_cache/ (part (c) costs hours; delete the cache after changing the
    code). Returns (history, wall s, accepted steps, rejected steps)."""
    f = _cache_file(model, scheme, maxh, dt, max(times), **time_keys)
    if f.exists():
        d = np.load(f)
        return d["h"], float(d["wall"]), int(d["steps"]), int(d["rejected"]) if "rejected" in d else 0
    _, h, wall, steps, rej = paper_run(model, scheme, maxh, times, dt=dt, **time_keys)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = f.with_suffix(".tmp.npz")
    np.savez(tmp, h=h, wall=wall, steps=steps, rejected=rej)
    tmp.replace(f)
    return h, wall, steps, rej


BDF2_TAUS = (1e-2, 5e-3, 2.5e-3)
EULER_TAUS = (1e-2, 5e-3, 2.5e-3)
TOLS = (1e-3, 3e-4)
ADAPTIVE = {"adaptive": True, "dt_max": 0.05}
C_TIMES = tuple(np.round(np.arange(0.1, 1.0 + 1e-9, 0.1), 10))     # part (c): U_H at t = 0.1, …, 1


def part_adaptive_runs(quick: bool, models=None, maxh: float = 0.2) -> str:
    """Only the adaptive runs of part (c), into the cache."""
    models = models or ("nsh", "nsh_asym", "be", "lh")
    times = C_TIMES
    out = []
    for model in models:
        for tol in TOLS:
            _, wall, steps, rej = cached_run(model, "bdf2", maxh, times, 1e-3, **ADAPTIVE, tol=tol)
            out.append(f"{model} bdf2 tol={tol:g}: {steps} + {rej} steps, {wall:.0f} s")
            print(out[-1], flush=True)
    return "\n".join(out)


def part_fixed(quick: bool, models=None, maxh: float = 0.2) -> str:
    """Only the fixed-τ runs of part (c), into the cache (to run them beside other work; ``adaptive`` then reads
    them)."""
    models = models or ("nsh", "nsh_asym", "be", "lh")
    times = C_TIMES
    out = []
    for model in models:
        for scheme, taus in (("bdf2", BDF2_TAUS), ("euler", EULER_TAUS)):
            for tau in taus:
                _, wall, steps, _ = cached_run(model, scheme, maxh, times, tau)
                out.append(f"{model} {scheme} τ={tau:g}: {steps} steps, {wall:.0f} s")
                print(out[-1], flush=True)
    return "\n".join(out)


def part_adaptive(quick: bool, models=None, maxh: float = 0.2) -> str:
    times = C_TIMES
    T = max(times)
    lines = [f"## (c) adaptive BDF2 against fixed-τ Euler, paper experiment, maxh {maxh:g}, t ≤ {T:g}", "",
             "The answer A = (U_H(0.1), …, U_H(1), t(17), t(11.5), t(10)), read off a cubic spline through each "
             "run's step history. Reference: Richardson extrapolation (order 2) of fixed-τ BDF2 runs with τ = "
             f"{BDF2_TAUS[-2]:g} and {BDF2_TAUS[-1]:g}; the observed order p of the three fixed-τ BDF2 runs is "
             "stated per model. Error = max relative deviation over the 13 numbers. Euler is measured against the "
             "same reference and against its own τ → 0 limit (Richardson, order 1, from its two smallest τ): the "
             "two mesh motions (§15.1) have different τ → 0 limits on a fixed mesh, a space error that the second "
             "column removes. First step of the adaptive runs: 1e-3, dt_max 0.05.", "",
             "| model | scheme | tol / τ | steps (accepted + rejected) | wall s | error vs BDF2 reference | "
             "error vs own limit |", "|---|---|---|---|---|---|---|"]
    models = models or (("nsh", "lh") if quick else ("nsh", "nsh_asym", "be", "lh"))
    for model in models:
        a = [_answer(cached_run(model, "bdf2", maxh, times, tau)[0], times) for tau in BDF2_TAUS]
        ref = (4 * a[2] - a[1]) / 3
        p = float(np.log2(np.nanmax(np.abs(a[0] - a[1]) / ref) / np.nanmax(np.abs(a[1] - a[2]) / ref)))
        for tau, ai in zip(BDF2_TAUS, a):
            h, wall, steps, _ = cached_run(model, "bdf2", maxh, times, tau)
            err = float(np.nanmax(np.abs(ai - ref) / ref))
            lines.append(f"| {model} | bdf2 fixed | {tau:g} | {steps} | {wall:.0f} | {fmt(err)} | |")
        lines.append(f"| {model} | observed order of the fixed BDF2 runs (max-norm of successive differences) | | | | "
                     f"p = {p:.2f} | |")
        # the Euler runs in the cache, at least the two largest τ (the smallest costs most)
        taus_e = [t for t in EULER_TAUS if _cache_file(model, "euler", maxh, t, T).exists()]
        taus_e = sorted(set(taus_e) | set(EULER_TAUS[:2]), reverse=True)
        euler = {tau: cached_run(model, "euler", maxh, times, tau) for tau in taus_e}
        ans = {tau: _answer(v[0], times) for tau, v in euler.items()}
        ref_e = 2 * ans[taus_e[-1]] - ans[taus_e[-2]]
        tmin = taus_e[-1]
        e_min = (float(np.nanmax(np.abs(ans[tmin] - ref) / ref)), float(np.nanmax(np.abs(ans[tmin] - ref_e) / ref_e)))
        for tol in TOLS:
            h, wall, steps, rej = cached_run(model, "bdf2", maxh, times, 1e-3, **ADAPTIVE, tol=tol)
            err = float(np.nanmax(np.abs(_answer(h, times) - ref) / ref))
            # fixed-τ Euler of the same error, extrapolated at order 1 from its smallest τ
            eq = [T / tmin * e / err for e in e_min]
            lines.append(f"| {model} | bdf2 adaptive | {tol:g} | {steps} + {rej} | {wall:.0f} | {fmt(err)} | "
                         f"Euler of the same error: ≈ {eq[0]:.0f} / {eq[1]:.0f} steps (BDF2 reference / own limit), "
                         f"{eq[0] / (steps + rej):.0f}× / {eq[1] / (steps + rej):.0f}× |")
            print(lines[-1], flush=True)
        for tau, (h, wall, steps, _) in euler.items():
            e1 = float(np.nanmax(np.abs(ans[tau] - ref) / ref))
            e2 = float(np.nanmax(np.abs(ans[tau] - ref_e) / ref_e))
            lines.append(f"| {model} | euler fixed | {tau:g} | {steps} | {wall:.0f} | {fmt(e1)} | {fmt(e2)} |")
            print(lines[-1], flush=True)
        diff = float(np.nanmax(np.abs(ref_e - ref) / ref))
        lines.append(f"| {model} | Euler limit − BDF2 limit (space error of the mesh motion) | | | | {fmt(diff)} | |")
    return "\n".join(lines)


SPACE_MAXH = (0.3, 0.2, 0.15)
SPACE_TAUS = (5e-3, 2.5e-3)


def _space_run(model: str, h: float, tau: float, T: float):
    """A fixed-τ BDF2 run to T; a cached longer run of part (c) is the same trajectory and is reused."""
    longer = _cache_file(model, "bdf2", h, tau, max(C_TIMES))
    if longer.exists():
        d = np.load(longer)
        return d["h"], float(d["wall"]) * T, int(d["steps"])
    r = cached_run(model, "bdf2", h, (T,), tau)
    return r[0], r[1], r[2]


def part_space(quick: bool, models=None, T: float = 0.4) -> str:
    """Space convergence of the crossing times (what resolution Fig. results needs for 1 %): fixed-τ BDF2 at
    τ = 5e-3 and 2.5e-3, Richardson-extrapolated in τ (order 2), at maxh 0.3, 0.2, 0.15; the h → 0 limit by
    Richardson extrapolation with the observed order of the three."""
    models = models or ("nsh", "nsh_asym", "be", "lh")
    lines = [f"## (d) space convergence of t(17), t(11.5), t(10): BDF2, τ → 0 from τ = {SPACE_TAUS}, maxh {SPACE_MAXH}",
             "", "Crossing times read off a cubic spline through the step history of fixed-τ BDF2 runs at τ = 5e-3 and "
             "2.5e-3, extrapolated to τ → 0 (order 2; the largest τ correction is given: at τ = 5e-3 alone LH t(17) "
             "carries a 1.3 % time error). p: observed order in h (maxh ratios 1.5 and 1.333, solved for p); "
             "'limit': Richardson extrapolation from the two finest with p clipped to [1, 4], p = 2 where the two "
             "differences change sign. The meshes are unstructured (netgen), so maxh is not a clean refinement "
             "parameter: the limits are uncertain by about the last difference. The deviation column is relative "
             "to the limit. Wall time of the τ = 2.5e-3 run (T = 0.4), with other jobs on the 2 cores.", "",
             "| model | maxh | wall s | t(17) | t(11.5) | t(10) | τ correction | max deviation from limit |",
             "|---|---|---|---|---|---|---|---|"]
    from scipy.optimize import brentq
    for model in models:
        tc, walls, corr = {}, {}, {}
        for h in SPACE_MAXH:
            a5, a25 = (_answer(_space_run(model, h, tau, T)[0], ()) for tau in SPACE_TAUS)
            tc[h] = a25 + (a25 - a5) / 3
            corr[h] = float(np.nanmax(np.abs(tc[h] - a5) / tc[h]))
            walls[h] = _space_run(model, h, SPACE_TAUS[1], T)[1]
        h1, h2, h3 = SPACE_MAXH
        limit = []
        for i in range(3):
            e1, e2 = tc[h1][i] - tc[h2][i], tc[h2][i] - tc[h3][i]
            try:
                q = brentq(lambda q: e1 / e2 - (h1**q - h2**q) / (h2**q - h3**q), 0.2, 8.0)
            except ValueError:
                q = 2.0
            q = min(max(q, 1.0), 4.0)
            limit.append(tc[h3][i] + (tc[h3][i] - tc[h2][i]) / ((h2 / h3) ** q - 1))
        limit = np.array(limit)
        for h in SPACE_MAXH:
            dev = float(np.nanmax(np.abs(tc[h] - limit) / limit))
            cells = [model, f"{h:g}", f"{walls[h]:.0f}", *[f"{x:.4f}" for x in tc[h]], fmt(corr[h]), fmt(dev)]
            lines.append("| " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
        lines.append("| " + " | ".join([model, "limit", "", *[f"{x:.4f}" for x in limit], "", ""]) + " |")
    return "\n".join(lines)


from time_accuracy_motions import part_agreement, part_defaults, part_l2, part_motions, part_reparametrize, part_residual, part_startup   # noqa: E402 (issue 21)

PARTS = {"mode": part_mode, "paper": part_paper, "adaptive": part_adaptive, "fixed": part_fixed,
         "adaptive_runs": part_adaptive_runs, "space": part_space, "motions": part_motions,
         "defaults": part_defaults, "residual": part_residual, "l2": part_l2,
         "startup": part_startup, "reparametrize": part_reparametrize,
         "agreement": part_agreement}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=[*PARTS, "all"])
    ap.add_argument("--quick", action="store_true", help="fewer τ values / models (a smoke run)")
    ap.add_argument("--models", help="comma-separated subset (paper, adaptive): nsh, nsh_asym, be, lh")
    ap.add_argument("--maxh", type=float, help="mesh size of parts adaptive and fixed (default 0.2) and agreement "
                                               "(default 0.3)")
    args = ap.parse_args(argv)
    for name in (PARTS if args.part == "all" else [args.part]):
        t0 = time.perf_counter()
        models = tuple(args.models.split(",")) if args.models else None
        own = {"adaptive": 0.2, "fixed": 0.2, "adaptive_runs": 0.2, "agreement": 0.3}   # parts with a mesh option
        kw = {"maxh": args.maxh} if name in own and args.maxh is not None else {}
        text = PARTS[name](args.quick, *([models] if models else []), **kw) + \
            f"\n\n(wall time of this part: {time.perf_counter() - t0:.0f} s)\n"
        suffix = f"_{'_'.join(models)}" if models else ""
        if name in ("adaptive", "agreement") and kw and kw["maxh"] != own[name]:
            suffix += f"_h{args.maxh:g}"
        if not args.quick and name in ("mode", "paper", "adaptive", "space", "motions", "defaults", "residual", "l2",
                                                    "startup", "reparametrize", "agreement"):
            atomic_write_text(HERE / f"time_accuracy_{name}{suffix}.md", text)
        print(text, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
