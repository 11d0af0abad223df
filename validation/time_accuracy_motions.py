"""Schemes × mesh motions on the paper experiment (issue 21; docs/numerics.md §15): τ → 0 limits, orders, the
default adaptive run, the energy residual, coarse meshes. Called by ``validation/time_accuracy.py``:

    python validation/time_accuracy.py motions    # fixed-τ runs of every (scheme, motion), maxh 0.3 / 0.2 / 0.15
    python validation/time_accuracy.py defaults   # the default adaptive runs against those limits; maxh 0.5 … 0.2

Fixed-τ runs are cached in runs/time_accuracy_cache/ (delete it after changing the code). Numbers: the crossing
times t(17), t(11.5), t(10) of U_H and U_H(t) on [0.05, 0.6], from a cubic spline through every step. The τ → 0
limit of one (scheme, motion, mesh) is the Richardson extrapolation of its two smallest τ with the order observed
from the three (clipped to [0.5, 3]); the differences between limits at one mesh are space errors (the motions are
different space discretisations), the distance of a run from its own limit is its time error.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

import lipidflow

HERE = Path(__file__).resolve().parent
CACHE = HERE.parent / "runs" / "time_accuracy_cache"
T_END = 0.6
GRID = np.round(np.arange(0.05, 0.6 + 1e-9, 0.01), 10)
COLUMNS = ("t", "U_H", "E_total", "dissipation", "energy_residual", "area_drift")
MODELS = {"nsh": {"name": "nsh", "kappa": 0.2, "H0": 0.0},
          "lh": {"name": "lh", "kappa": 0.2, "kappa_bar": 0.2, "H0": -1.77, "L": 0.1, "varpi": 1.0}}
#: the paper's time stepping: backward Euler, BGN, A₀ restored every step (docs/numerics.md §7)
PAPER = {"time": {"scheme": "euler", "adaptive": False}, "mesh": {"motion": "bgn"},
         "constraints": {"area_relaxation_time": 0.0}}


def config(model: str, maxh: float, t_end: float = T_END, **tables) -> dict:
    cfg = {"surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 5, "m": 3, "amplitude": 0.5}]},
           "model": MODELS[model], "time": {"t_end": t_end}}
    for k, v in tables.items():
        cfg[k] = {**cfg.get(k, {}), **v}
    return cfg


def run(cfg: dict):
    """(history array of COLUMNS, wall s, accepted, rejected, summary items) of one run."""
    sim = lipidflow.build_simulation(lipidflow.parse_config(cfg))
    rows = [[sim.row.get(c, 0.0) if c != "t" else 0.0 for c in COLUMNS]]
    sim.add_callback(lambda s: rows.append([s.row[c] for c in COLUMNS]))
    t0 = time.perf_counter()
    sim.run()
    items = sim.summary_items()
    return np.array(rows), time.perf_counter() - t0, sim.clock.step, items.get("rejected_steps", 0), items


def cached(name: str, cfg: dict):
    f = CACHE / f"{name}.npz"
    if f.exists():
        d = np.load(f, allow_pickle=True)
        return d["h"], float(d["wall"]), int(d["steps"]), int(d["rejected"]), d["items"].item()
    h, wall, steps, rej, items = run(cfg)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = f.with_suffix(".tmp.npz")
    np.savez(tmp, h=h, wall=wall, steps=steps, rejected=rej, items=np.array(items, dtype=object))
    tmp.replace(f)
    return h, wall, steps, rej, items


def answer(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(crossing times t(17), t(11.5), t(10); U_H on GRID) from a cubic spline through the step history."""
    from time_accuracy import _answer    # noqa: PLC0415 (time_accuracy imports this module)

    out = _answer(h[:, :2], GRID)
    return out[len(GRID):], out[:len(GRID)]


def fixed(model, maxh, scheme, motion, tau):
    # the defaults' start: the graded start (docs/numerics.md §15.4) for BDF2 with the area motion only
    tables = {"time": {"scheme": scheme, "adaptive": False, "dt": tau}, "mesh": {"motion": motion}}
    if (scheme, motion) == ("euler", "bgn"):
        tables["constraints"] = {"area_relaxation_time": 0.0}     # the paper's scheme exactly
    tag = "_gs4" if (scheme, motion) == ("bdf2", "area") else ""
    return cached(f"m_{model}_h{maxh:g}_{scheme}_{motion}_dt{tau:g}{tag}", config(model, maxh, **tables))


def limit(values: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """Richardson limit from the last two of three τ-halvings, with the observed order (clipped to [0.5, 3])."""
    a, b, c = values[-3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = float(np.nanmedian(np.log2(np.abs(a - b) / np.abs(b - c))))
    p = min(3.0, max(0.5, p if np.isfinite(p) else 1.0))
    return c + (c - b) / (2**p - 1), p


TAUS = {"bdf2": (1e-2, 5e-3, 2.5e-3), "euler": (5e-3, 2.5e-3, 1.25e-3)}
COMBOS = (("bdf2", "area"), ("euler", "area"), ("euler", "bgn"), ("bdf2", "bgn"))


def part_motions(quick: bool = False) -> str:
    plan = [(0.3, "nsh"), (0.3, "lh"), (0.2, "nsh")] if not quick else [(0.3, "nsh")]
    out = ["## (e) schemes × mesh motions, paper experiment: τ → 0 limits and orders", "",
           "Fixed τ, t ≤ 0.6. t(·) = crossing times of U_H; 'limit' = Richardson limit of the (scheme, motion) from "
           "its three τ with the observed order p; 'EOC max U' = log₂ of the ratio of successive max-norm "
           "differences of U_H(t) on [0.05, 0.5] (self-convergence). BDF2 with the area motion with its graded start "
           "(the first step in 4 halvings, `time.startup_levels`; docs/numerics.md §15.4), the others without (their "
           "default). h → 0 limits (time_accuracy_space.md): NSH "
           "t(17), t(11.5), t(10) = 0.0779, 0.1637, 0.1923; LH 0.1110, 0.2363, 0.2644.", "",
           "| model | maxh | scheme | motion | τ | steps | wall s | t(17) | t(11.5) | t(10) |", "|" + "---|" * 10]
    limits = {}
    for maxh, model in plan:
        if True:
            for scheme, motion in COMBOS:
                if maxh < 0.3 and (scheme, motion) == ("bdf2", "bgn"):
                    continue       # first order and no better than Euler + BGN at 0.3 (below); not repeated
                if maxh < 0.3 and (scheme, motion) == ("euler", "area"):
                    continue       # (time) the BDF2 limit of the same motion stands for it
                if maxh < 0.2 and motion == "bgn":
                    continue
                tcs, us = [], []
                for tau in TAUS[scheme]:
                    h, wall, steps, _, _ = fixed(model, maxh, scheme, motion, tau)
                    tc, u = answer(h)
                    tcs.append(tc)
                    us.append(u)
                    out.append(f"| {model} | {maxh:g} | {scheme} | {motion} | {tau:g} | {steps} | {wall:.0f} | "
                               + " | ".join(f"{x:.4f}" for x in tc) + " |")
                    print(out[-1], flush=True)
                lim, p = limit(tcs)
                sel = GRID <= 0.5 + 1e-9
                d1, d2 = (np.abs(us[0] - us[1])[sel].max(), np.abs(us[1] - us[2])[sel].max())
                limits[(model, maxh, scheme, motion)] = (lim, limit(us)[0])
                out.append(f"| {model} | {maxh:g} | {scheme} | {motion} | **limit** (p {p:.2f}; EOC max U "
                           f"{np.log2(d1 / d2):.2f}) | | | " + " | ".join(f"**{x:.4f}**" for x in lim) + " |")
                print(out[-1], flush=True)
    out += ["", "Agreement of the τ → 0 limits of the two schemes with the same motion (max relative difference "
            "over the three crossing times):", "", "| model | maxh | motion | euler vs bdf2 |", "|---|---|---|---|"]
    for (model, maxh, scheme, motion), (lim, _) in limits.items():
        if scheme == "bdf2" and (model, maxh, "euler", motion) in limits:
            other = limits[(model, maxh, "euler", motion)][0]
            out.append(f"| {model} | {maxh:g} | {motion} | {np.max(np.abs(lim - other) / other):.2%} |")
    np.save(CACHE / "limits.npy", np.array(list(limits.items()), dtype=object), allow_pickle=True)
    return "\n".join(out)


def part_defaults(quick: bool = False) -> str:
    """The default adaptive run (and with motion = "bgn") at maxh 0.3 against the limits of part (e); maxh
    0.5 … 0.2 to t = 1 with the defaults: steps, rejections, stalls, energy residual."""
    lim_file = CACHE / "limits.npy"
    limits = dict(np.load(lim_file, allow_pickle=True)) if lim_file.exists() else {}
    out = ["## (f) the default adaptive run (tol 1e-3) against the τ → 0 limit of its motion, maxh 0.3", "",
           "Errors relative to the limit of the same (scheme, motion) of part (e): max over U_H(t), t ∈ [0.05, 0.6] "
           "(relative to U_H there) and over the three crossing times. Steps = accepted + rejected.", "",
           "| model | motion | controller | steps | wall s | U_H(t) error | crossing-time error | stalled | dt_min |",
           "|" + "---|" * 9]
    for model in ("nsh", "lh"):
        for motion, ctrl in (("area", "i"), ("area", "pi"), ("bgn", "i"))[: 3 if model == "nsh" else None]:
            if model != "nsh" and ctrl == "pi":
                continue
            key = (model, 0.3, "bdf2", motion)
            h, wall, steps, rej, items = cached(f"d_{model}_h0.3_{motion}_{ctrl}",
                                                config(model, 0.3, mesh={"motion": motion},
                                                       time={"controller": ctrl}))
            tc, u = answer(h)
            if key in limits:
                lim_tc, lim_u = limits[key]
                eu, et = np.max(np.abs(u - lim_u) / lim_u), np.max(np.abs(tc - lim_tc) / lim_tc)
                errs = f"{eu:.2%} | {et:.2%}"
            else:
                errs = "— | —"
            out.append(f"| {model} | {motion} | {ctrl} | {steps} + {rej} | {wall:.0f} | {errs} | "
                       f"{items.get('stalled_accepts', 0)} | {items.get('dt_min_accepts', 0)} |")
            print(out[-1], flush=True)
    out += ["", "## (g) the defaults to t = 1 on coarse to fine meshes (NSH, paper experiment)", "",
            "Capped at 1500 accepted steps: a row with t < 1 did not get there.", "",
            "| maxh | t reached | accepted | rejected | stalled | dt_min | wall s | max |r| / max D | max |area drift| |",
            "|" + "---|" * 9]
    for maxh in ((0.4, 0.3) if quick else (0.4, 0.3, 0.2, 0.5)):
        h, wall, steps, rej, items = cached(f"g_nsh_h{maxh:g}", config("nsh", maxh, t_end=1.0,
                                                                      time={"max_steps": 1500}))
        r, D = np.abs(h[1:, 4]), h[1:, 3]
        out.append(f"| {maxh:g} | {h[-1, 0]:.3g} | {steps} | {rej} | {items.get('stalled_accepts', 0)} | "
                   f"{items.get('dt_min_accepts', 0)} | {wall:.0f} | {r.max() / D.max():.2%} | "
                   f"{np.abs(h[:, 5]).max():.1e} |")
        print(out[-1], flush=True)
    return "\n".join(out)


def part_l2(quick: bool = False) -> str:
    """(i) the l = 2 relaxation with the defaults against theory (docs/numerics.md §12): the time error (defaults
    against fixed-τ BDF2 at τ = 0.005 on the same mesh) and the space error (that reference against theory)."""
    from time_accuracy import analytic_mode, fit_mode, mode_run   # noqa: PLC0415

    out = ["## (i) l = 2 relaxation with the defaults against theory", "",
           "NSH, κ = 0.2, υ = 1, amplitude 0.05; σ, ω fitted to a(t) = ∫(|X| − R₀)Y₂₀/∫Y₂₀² (as in (a)). 'time' = "
           "defaults − fixed BDF2 τ = 0.005 (same mesh), 'space' = that reference − theory.", "",
           "| ρ | maxh | quantity | theory | reference τ = 0.005 | defaults | time error | space error | wall s (defaults) |",
           "|" + "---|" * 9]
    for maxh in ((0.2,) if quick else (0.2, 0.15)):
        for rho, T, t_min in ((0.0, 2.0, 0.3), (1.0, 6.0, 0.5)):
            ref, _, R = mode_run("bdf2", rho, 0.005, T, 0.04, maxh=maxh)
            cfg_rec = mode_run(None, rho, None, T, 0.04, maxh=maxh)
            sig_ex, om_ex = analytic_mode(2, R, rho)
            fr, fd = fit_mode(ref, rho, t_min), fit_mode(cfg_rec[0], rho, t_min)
            for k, (name, ex) in enumerate((("σ", sig_ex), ("ω", om_ex))):
                if rho == 0 and k == 1:
                    continue
                out.append(f"| {rho:g} | {maxh:g} | {name} | {ex:.4f} | {fr[k]:.4f} | {fd[k]:.4f} | "
                           f"{(fd[k] - fr[k]) / abs(ex):+.2%} | {(fr[k] - ex) / abs(ex):+.2%} | "
                           f"{cfg_rec[1]:.0f} |")
                print(out[-1], flush=True)
    return "\n".join(out)


def part_startup(quick: bool = False) -> str:
    """(j) what spoils BDF2's order on the paper experiment: the initial layer. Fixed-τ BDF2, NSH, maxh 0.3, with
    and without the graded start (time.startup_levels); self-convergence of U_H(t) in the max norm over two windows."""
    taus = (0.01, 0.005, 0.0025) if quick else (0.01, 0.005, 0.0025, 0.00125)
    out = ["## (j) the initial layer and the graded start (BDF2, NSH, maxh 0.3, fixed τ)", "",
           "Max-norm differences of U_H(t) between successive τ and their EOC; 'argmax' = where the larger "
           "difference is. m = time.startup_levels (the first step in m halvings; docs/numerics.md §15.4).", "",
           "| m | τ pair | max diff [0.05, 0.5] | EOC | argmax t | max diff [0.1, 0.5] | EOC |", "|" + "---|" * 7]
    for m in (0, 4):
        us = []
        for tau in taus:
            tables = {"time": {"scheme": "bdf2", "adaptive": False, "dt": tau, "startup_levels": m},
                      "mesh": {"motion": "area"}}
            h = cached(f"s_nsh_h0.3_bdf2_m{m}_dt{tau:g}", config("nsh", 0.3, **tables))[0]
            us.append(answer(h)[1])
        w1, w2 = (GRID >= 0.05 - 1e-9) & (GRID <= 0.5 + 1e-9), (GRID >= 0.1 - 1e-9) & (GRID <= 0.5 + 1e-9)
        d = [np.abs(a - b) for a, b in zip(us, us[1:])]
        for i in range(len(d)):
            e1 = f"{np.log2(d[i - 1][w1].max() / d[i][w1].max()):.2f}" if i else ""
            e2 = f"{np.log2(d[i - 1][w2].max() / d[i][w2].max()):.2f}" if i else ""
            out.append(f"| {m} | {taus[i]:g} / {taus[i + 1]:g} | {d[i][w1].max():.2e} | {e1} | "
                       f"{GRID[w1][d[i][w1].argmax()]:.2f} | {d[i][w2].max():.2e} | {e2} |")
            print(out[-1], flush=True)
    return "\n".join(out)


def part_agreement(quick: bool = False, maxh: float = 0.3) -> str:
    """(l) Euler's τ → 0 limit with the area motion from two more halvings (its observed order at the τ of (e) is
    ≈ 0.5, too low for a reliable three-point limit), against BDF2's from the τ of table (e) and one more halving
    (at maxh 0.2 the three τ of (e) give p 0.5); NSH, maxh 0.3 (or ``maxh``)."""
    head = ["| τ | steps | wall s | t(17) | t(11.5) | t(10) |", "|---|---|---|---|---|---|"]
    out = [f"## (l) Euler + area, NSH, maxh {maxh:g}: the τ → 0 limit from smaller τ, against BDF2 + area", "", *head]

    def table(scheme, taus):
        tcs = []
        for tau in taus:
            h, wall, steps, _, _ = fixed("nsh", maxh, scheme, "area", tau)
            tcs.append(answer(h)[0])
            out.append(f"| {tau:g} | {steps} | {wall:.0f} | " + " | ".join(f"{x:.4f}" for x in tcs[-1]) + " |")
            print(out[-1], flush=True)
        lim, p = limit(tcs)
        out.append(f"| **limit** (last three, p {p:.2f}) | | | " + " | ".join(f"**{x:.4f}**" for x in lim) + " |")
        return lim

    euler = table("euler", (0.005, 0.0025, 0.00125, 0.000625, 0.0003125))
    out += ["", "BDF2 + area (graded start) at the τ of table (e) and one more halving; its limit from the last three:",
            "", *head]
    bdf2 = table("bdf2", TAUS["bdf2"] + (TAUS["bdf2"][-1] / 2,))
    out += ["", f"Largest relative difference of the two limits: {np.max(np.abs(euler - bdf2) / bdf2):.2%}."]
    return "\n".join(out)


def part_reparametrize(quick: bool = False) -> str:
    """(k) mesh.reparametrize_dt (a BGN pass with the fields and histories carried, every T_r of simulated time):
    fixed-τ BDF2 orders and limits at maxh 0.3, the default adaptive run with it against that limit, and maxh 0.5
    to t = 1 (where the area motion alone blows up at t ≈ 0.27). Without the tangential relaxation (its alternative;
    docs/numerics.md §15.1)."""
    T_r = 0.02
    taus = (0.01, 0.005, 0.0025, 0.00125)
    out = [f"## (k) reparametrisation every T_r = {T_r:g} (`mesh.reparametrize_dt`), NSH, paper experiment", "",
           "Instead of the tangential relaxation (`mesh.tangential_relaxation = 0` in every run of this table).", "",
           "Fixed-τ BDF2 (graded start) at maxh 0.3: crossing times and self-convergence of U_H(t) on [0.05, 0.5]; "
           "limit = Richardson (order 2) of the two smallest τ.", "",
           "| τ | steps | t(17) | t(11.5) | t(10) | max diff to next τ | EOC |", "|" + "---|" * 7]
    hs = [cached(f"r_nsh_h0.3_bdf2_T{T_r:g}_dt{tau:g}",
                 config("nsh", 0.3, time={"scheme": "bdf2", "adaptive": False, "dt": tau, "startup_levels": 4},
                        mesh={"motion": "area", "reparametrize_dt": T_r, "tangential_relaxation": 0})) for tau in taus]
    ans = [answer(h[0]) for h in hs]
    sel = GRID <= 0.5 + 1e-9
    d = [np.abs(a[1] - b[1])[sel].max() for a, b in zip(ans, ans[1:])]
    for i, (tau, h, a) in enumerate(zip(taus, hs, ans)):
        diff = f"{d[i]:.2e}" if i < len(d) else ""
        eoc = f"{np.log2(d[i - 1] / d[i]):.2f}" if 0 < i < len(d) else ""
        out.append(f"| {tau:g} | {h[2]} | " + " | ".join(f"{x:.4f}" for x in a[0]) + f" | {diff} | {eoc} |")
        print(out[-1], flush=True)
    lim_tc = ans[-1][0] + (ans[-1][0] - ans[-2][0]) / 3
    lim_u = ans[-1][1] + (ans[-1][1] - ans[-2][1]) / 3
    out.append("| **limit** | | " + " | ".join(f"**{x:.4f}**" for x in lim_tc) + " | | |")
    out += ["", "The defaults (adaptive BDF2, tol 1e-3) with it: maxh 0.3 to t = 0.6 against the limit above; maxh 0.5 "
            "to t = 1 (capped at 1500 accepted steps).", "",
            "| maxh | t reached | accepted + rejected | stalled | dt_min | wall s | U_H(t) error | crossing-time error |",
            "|" + "---|" * 8]
    for maxh, t_end in ((0.3, T_END), (0.5, 1.0)):
        h, wall, steps, rej, items = cached(f"r_nsh_h{maxh:g}_defaults_T{T_r:g}_t{t_end:g}",
                                            config("nsh", maxh, t_end=t_end, time={"max_steps": 1500},
                                                   mesh={"reparametrize_dt": T_r, "tangential_relaxation": 0}))
        errs = "| "
        if maxh == 0.3:
            tc, u = answer(h)
            errs = f"{np.max(np.abs(u - lim_u) / lim_u):.2%} | {np.max(np.abs(tc - lim_tc) / lim_tc):.2%}"
        out.append(f"| {maxh:g} | {h[-1, 0]:.3g} | {steps} + {rej} | {items.get('stalled_accepts', 0)} | "
                   f"{items.get('dt_min_accepts', 0)} | {wall:.0f} | {errs} |")
        print(out[-1], flush=True)
    return "\n".join(out)


def part_residual(quick: bool = False) -> str:
    """Table (h) from the cached runs of (e) and (g): the energy residual against the dissipation."""
    out = ["## (h) energy_residual r = ∂_τE + D (the scheme's difference quotient) against the dissipation D", "",
           "Fixed-τ runs of (e), t ≤ 0.6, NSH. Columns: the largest |r| after the first step and its value at the "
           "first step, both relative to max D; the mean of r over t ∈ [0.05, 0.6] (a signed number: < 0 is numerical "
           "dissipation, > 0 a space error, docs/numerics.md §8).", "",
           "| maxh | scheme | motion | τ | max |r|/max D (n ≥ 2) | r at step 1 / max D | mean r, t ≥ 0.05 | max D |",
           "|" + "---|" * 8]
    for f in sorted(CACHE.glob("m_nsh_*.npz")):
        parts = f.stem.split("_")          # m, nsh, h0.3, scheme, motion, dt...
        maxh, scheme, motion, tau = float(parts[2][1:]), parts[3], parts[4], float(parts[5][2:])
        if scheme == "bdf2" and motion == "area" and parts[-1] != "gs4":
            continue                       # before the graded start (cache of an earlier version)
        h = np.load(f, allow_pickle=True)["h"]
        r, D, t = h[1:, 4], h[1:, 3], h[1:, 0]
        sel = t >= 0.05
        out.append(f"| {maxh:g} | {scheme} | {motion} | {tau:g} | {np.abs(r[1:]).max() / D.max():.2%} | "
                   f"{r[0] / D.max():.2%} | {r[sel].mean():.3g} | {D.max():.3g} |")
    out += ["", "The early phase in h: BDF2 at τ = 5e-4 (the fixed-τ rows above put the time part of r far below this), "
            "t ≤ 0.05; mean r and mean D over t ∈ [0.01, 0.05] (while the velocity ramps up).", "",
            "| motion | maxh | mean r | mean D | mean r / mean D |", "|---|---|---|---|---|"]
    for motion in ("area", "bgn"):
        for maxh in ((0.3,) if quick else (0.3, 0.2, 0.15)):
            h = cached(f"e_nsh_h{maxh:g}_bdf2_{motion}_early",
                       config("nsh", maxh, t_end=0.05, time={"scheme": "bdf2", "adaptive": False, "dt": 5e-4},
                              mesh={"motion": motion}))[0]
            sel = h[:, 0] > 0.01
            r, D = h[sel, 4].mean(), h[sel, 3].mean()
            out.append(f"| {motion} | {maxh:g} | {r:.3g} | {D:.3g} | {r / D:+.1%} |")
            print(out[-1], flush=True)
    return "\n".join(out)


if __name__ == "__main__":   # pragma: no cover
    os.environ.setdefault("NGS_NUM_THREADS", "1")
    print(part_motions())
