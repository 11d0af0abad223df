"""Remeshing (issue 22; docs/remeshing.md): what a remesh costs in accuracy and time.

(a) The Stokes l = 2 mode (ρ = 0, amplitude 0.05, fixed-τ BDF2 τ = 0.02, t ≤ 2): the decay rate σ fitted on
    t ≥ 0.3 without remeshing and with a forced remesh every 10 steps (the size maxh everywhere), history
    transferred or BDF2 restarted; at maxh 0.45, 0.3, 0.2. The remeshed runs are on other meshes of about the same
    size, so their distance mixes the transfer error with the space error of a different mesh; the space error
    itself is the distance between the maxh rows.
(b) The paper experiment (NSH and LH, maxh 0.2, the defaults: adaptive BDF2, tol 1e-3) to t = 1, without and with
    a forced remesh every 20 steps: max |U_H/U_H,ref − 1| at the reference's output times (interpolated), the
    area and volume errors after each restore, the energy jumps, and the cost of a remesh in median steps of the
    run without remeshing (wall time of remesh + the first step after it, over the median step).

    cd validation && ../.venv/bin/python remeshing.py [a] [b] [c]    # ≈ 30 min on 2 cores; writes remeshing.md

(c) The error estimate's parts per step around the first remesh of the LH demo (maxh 0.3): the open question of
    (b), why remeshed adaptive runs take more steps.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import ngsolve as ngs

import lipidflow
from lipidflow.geometry.harmonics import real_harmonic_cf

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from time_accuracy import fit_mode  # noqa: E402


def mode(maxh: float, every: int, history: str = "transfer", tau: float = 0.02, T: float = 2.0, once: bool = False):
    cfg = lipidflow.parse_config({
        "surface": {"shape": "sphere", "maxh": maxh, "perturbation": [{"l": 2, "m": 0, "amplitude": 0.05}]},
        "model": {"name": "nsh", "rho": 0.0, "kappa": 0.2, "upsilon": 1.0},
        "time": {"dt": tau, "t_end": T, "scheme": "bdf2", "adaptive": False},
        "remesh": {"enabled": every > 0 or once, "every": every, "curvature_resolution": 0, "history": history,
                   "min_angle_deg": 0, "max_size_ratio": 1e6}})
    sim = lipidflow.build_simulation(cfg)
    if once:    # a mesh of the remesher's kind from the start: the σ of such a mesh, without transfers
        sim.remesher.apply(sim, "at t = 0")
    rec = []

    def amp(s_):
        s = s_.surface
        X = s.position
        r = ngs.Norm(X)
        Y = real_harmonic_cf(2, 0, X / r)
        R = math.sqrt(s_.state.A0 / (4 * math.pi))
        rec.append((s_.clock.t, s.integrate((r - R) * Y) / s.integrate(Y * Y)))

    amp(sim)
    sim.add_callback(amp, lipidflow.TimeInterval(0.04))
    sim.run()
    events = sim.remesher.events if sim.remesher else []
    return fit_mode(np.array(rec), 0.0, 0.3)[0], len(sim.surface.vertex_positions()), events


def part_a() -> list[str]:
    lines = ["## (a) Stokes l = 2 mode: decay rate with a forced remesh every 10 steps", "",
             "σ fitted to a(t) = A e^{σt} + c on t ≥ 0.3 (linear theory at zero amplitude: −1.8; the amplitude 0.05 "
             "lowers it by ≈ 4.8 %). *once*: remeshed at t = 0 only (a mesh of the remesher's kind, no transfer "
             "during the run). Δ against the run without remeshing and against *once*.", "",
             "| maxh | no remesh (elements) | once (elements) | every 10, transfer | Δ / Δ_once | every 10, BDF2 restart |"
             " Δ / Δ_once | max area error | max volume error |",
             "|---|---|---|---|---|---|---|---|---|"]
    for maxh in (0.45, 0.3, 0.2):
        s0, ne0, _ = mode(maxh, 0)
        s1, ne1, _ = mode(maxh, 0, once=True)
        s10, _, ev = mode(maxh, 10)
        s2, _, _ = mode(maxh, 10, "restart")
        ea = max(abs(e["area_error"]) for e in ev)
        evol = max(abs(e["volume_error"]) for e in ev)
        lines.append(f"| {maxh} | {s0:.4f} ({ne0}) | {s1:.4f} ({ne1}) | {s10:.4f} | {s10 / s0 - 1:+.2%} / "
                     f"{s10 / s1 - 1:+.2%} | {s2:.4f} | {s2 / s0 - 1:+.2%} / {s2 / s1 - 1:+.2%} | {ea:.1e} | "
                     f"{evol:.1e} (restored: {ev[0]['restored']}) |")
        print(lines[-1], flush=True)
    return lines + ["", "Near the sphere only the area can be restored (docs/remeshing.md): the volume error is "
                    "what the uniform shift leaves.", ""]


def paper(name: str, every: int, maxh: float = 0.2, t_end: float = 1.0):
    example = {"nsh": "nsh_sym_demo", "lh": "lh_demo"}[name]
    cfg = lipidflow.load_config(HERE.parent / "examples" / f"{example}.toml",
                                {"surface.maxh": maxh, "time.t_end": t_end, "remesh.enabled": every > 0,
                                 "remesh.every": every, "remesh.curvature_resolution": 0,
                                 "remesh.min_angle_deg": 0, "remesh.max_size_ratio": 1e6})
    sim = lipidflow.build_simulation(cfg)
    rows, steps = [(0.0, sim.diagnostics["U_H"])], []
    last = {"n": 0}

    def rec(s):
        rows.append((s.clock.t, s.diagnostics["U_H"]))
        remeshed = s.row.get("remeshed", 0)
        steps.append((s.timings["t_step"], remeshed, last["n"]))
        last["n"] = remeshed

    sim.add_callback(rec)
    t0 = time.perf_counter()
    sim.run()
    return np.array(rows), steps, (sim.remesher.events if sim.remesher else []), time.perf_counter() - t0


def part_b() -> list[str]:
    lines = ["## (b) The paper experiment at maxh 0.2 (defaults: adaptive BDF2, tol 1e-3), t ≤ 1, a forced remesh "
             "every 20 steps", "",
             "| model | steps (ref / remeshed) | remeshes | max \\|U_H/U_H,ref − 1\\| | max \\|area err\\| | "
             "max \\|volume err\\| | max \\|E jump\\| / E | remesh cost (median steps) | wall (ref / remeshed) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in ("nsh", "lh"):
        ref, st0, _, w0 = paper(name, 0)
        rem, st1, ev, w1 = paper(name, 20)
        U = np.interp(ref[:, 0], rem[:, 0], rem[:, 1])
        dev = np.max(np.abs(U / ref[:, 1] - 1))
        med = float(np.median([s[0] for s in st0]))
        # the remesh's own wall time plus the extra of the first step on the new mesh (analysis, factorisation)
        after = [s[0] for s in st1 if s[2] == 1]
        cost = [(e["wall_s"] + max(a - med, 0.0)) / med for e, a in zip(ev, after + [med] * len(ev))]
        E = abs(ref[0, 1])
        lines.append(f"| {name} | {len(st0)} / {len(st1)} | {len(ev)} | {dev:.2%} | "
                     f"{max(abs(e['area_error']) for e in ev):.1e} | {max(abs(e['volume_error']) for e in ev):.1e} | "
                     f"{max(abs(e['energy_jump']) for e in ev) / E:.2%} | {np.median(cost):.1f} "
                     f"({min(cost):.1f} … {max(cost):.1f}) | {w0:.0f} s / {w1:.0f} s |")
        print(lines[-1], flush=True)
    return lines + ["", NOTE_B, ""]


def part_c() -> list[str]:
    """The error estimate around the first forced remesh of the LH demo (maxh 0.3, defaults, a remesh every 20
    steps): τ and the estimate's parts per step (the open question of (b): the V part after a remesh)."""
    cfg = lipidflow.load_config(HERE.parent / "examples" / "lh_demo.toml",
                                {"time.t_end": 0.5, "remesh.enabled": True, "remesh.every": 20,
                                 "remesh.curvature_resolution": 0, "remesh.min_angle_deg": 0,
                                 "remesh.max_size_ratio": 1e6})
    sim = lipidflow.build_simulation(cfg)
    lines = ["## (c) The error estimate around a remesh (LH demo, maxh 0.3, a remesh every 20 steps)", "",
             "| step | τ | remeshed | err X | err V | err β |", "|---|---|---|---|---|---|"]
    while sim.clock.step < 32:
        sim.step()
        p = sim.stepper.estimator.parts if sim.stepper.estimator.last is not None else {}
        if sim.clock.step >= 15:
            cells = [f"{p[k]:.2e}" if k in p else "–" for k in ("X", "V", "beta")]
            lines.append(f"| {sim.clock.step} | {sim.stepper.dt_previous:.2e} | {sim.row['remeshed']} | "
                         + " | ".join(cells) + " |")
    return lines + ["", "No estimate in the two steps after the remesh (it restarts); V counts again from the "
                    "5th.", ""]


NOTE_B = ("The remeshed runs differ from the reference by a space error: two meshes of the same maxh give U_H's that "
          "differ by about 1 % at maxh 0.2 (the new mesh's own curvature after one remesh: −0.7 % on the initial "
          "surface, +1.4 % on the NSH state at step 20), and each remesh moves U_H by that much. They also take more "
          "steps: after a remesh the velocity part of the error estimate is much larger and stays so for the 12 "
          "steps measured (LH, maxh 0.3, remesh at t = 0.033: 6.6e-4 at τ = 2.0e-3 before it, 9.7e-4 at τ = 8.8e-4 "
          "after it: ≈ 17× at equal τ with BDF2's τ³; table (c)); neither resetting the area loop's integral nor "
          "switching off the tangential relaxation changed it (measured with a τ hold and BGN passes on the new "
          "nodes also in the code, both since removed); not explained yet.")


if __name__ == "__main__":
    parts = sys.argv[1:] or ["a", "b"]
    for name, fn in (("a", part_a), ("b", part_b), ("c", part_c)):   # each part's table is kept in its own file, rerun by name
        if name in parts:
            (HERE / f"remeshing_{name}.md").write_text("\n".join(fn()) + "\n")
    out = ["# Remeshing: transfer error and cost", "", "Generated by `cd validation && ../.venv/bin/python "
           "remeshing.py [a] [b] [c]` (docs/remeshing.md explains the method).", ""]
    for name in ("a", "b", "c"):
        f = HERE / f"remeshing_{name}.md"
        if f.exists():
            out.append(f.read_text())
    (HERE / "remeshing.md").write_text("\n".join(out))
    print("\n".join(out))
