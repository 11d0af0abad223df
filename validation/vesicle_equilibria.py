"""NSH relaxation of spheroids at fixed area and enclosed volume against the axisymmetric reference.

From a prolate spheroid of reduced volume v = 0.95, 0.9, 0.8 and an oblate one at v = 0.6 (area 4π), the surface
Navier–Stokes–Helfrich model (H0 = 0, κ = 0.2, [constraints] volume = "conserve") relaxes to a stationary shape. Its
reduced bending energy e = U_H/(8πκ), aspect ratio and pressure jump are compared with the constrained axisymmetric
minimisation of validation/axisymmetric_reference.py (an independent method: a spectral generating-curve
discretisation, no FEM), over a sequence of meshes.

Run:  .venv/bin/python validation/vesicle_equilibria.py [--maxh 0.3,0.2,0.15] [--cases prolate:0.8,oblate:0.6]
      [--rho 0,1] [--out validation/vesicle_equilibria.json]
Writes the table to stdout and (merging) to the JSON file; validation/vesicle_equilibria.md discusses it.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

KAPPA = 0.2
CASES = ("prolate:0.95", "prolate:0.9", "prolate:0.8", "oblate:0.6")


def config(kind: str, v: float, maxh: float, rho: float, t_end: float) -> dict:
    return {
        "surface": {"shape": "ellipsoid", "reduced_volume": v, "kind": kind, "maxh": maxh},
        "model": {"name": "nsh", "rho": rho, "kappa": KAPPA, "H0": 0.0},
        # the per-step area rule, as when validation/vesicle_equilibria.md was measured (the adaptive default since
        # is the PI loop, T_A = 0.02: its area error is smaller, e on the same mesh moves by < 5e-5; docs/numerics.md §13)
        "constraints": {"volume": "conserve", "area_relaxation_time": 0.0},
        "time": {"scheme": "bdf2", "adaptive": True, "tol": 1e-3, "dt": 1e-3, "dt_max": 0.5, "t_end": t_end},
        "output": {"vtk_every": 0, "plot": False},
    }


def gyration_aspect_curve(curve: dict) -> float:
    """√(∫z² dA / ∫(x²+y²)/2 dA) of the surface of revolution of a generating curve (s, r, z), about its
    centroid (z = 0 by symmetry): a sampling-free aspect ratio (1 for a sphere)."""
    s, r, z = (np.asarray(curve[k]) for k in ("s", "r", "z"))
    dA = 2 * np.pi * r   # per arc length
    izz = np.trapezoid(z**2 * dA, s)
    irr = np.trapezoid(r**2 / 2 * dA, s)
    return float(math.sqrt(izz / irr))


def shape_measures(surface) -> dict:
    """Aspect ratios about the z axis (the spheroid's axis, kept by the symmetric relaxation): the gyration aspect
    √(∫z²/∫(x²+y²)/2) (sampling-free, compared with the reference), and the z-extent / diameter and the thickness
    at the axis / diameter from the corners, edge midpoints and centroids of the elements."""
    import ngsolve as ngs

    from lipidflow.diagnostics.energies import _PTS

    A = surface.area()
    c = [float(x) / A for x in surface.integrate(surface.position)]
    X = surface.position - ngs.CF(tuple(c))
    izz = surface.integrate(X[2] ** 2)
    irr = surface.integrate((X[0] ** 2 + X[1] ** 2) / 2)
    ir = ngs.IntegrationRule(_PTS, [0.0] * len(_PTS))
    P = np.asarray(X(surface.mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND))).reshape(-1, 3)
    r, z = np.hypot(P[:, 0], P[:, 1]), P[:, 2]
    diameter = 2 * r.max()
    top, bottom = z > 0, z < 0   # the points closest to the axis on either side: the thickness at the axis
    axis = z[top][np.argmin(r[top])] - z[bottom][np.argmin(r[bottom])]
    return {"gyration_aspect": float(math.sqrt(izz / irr)), "aspect": float((z.max() - z.min()) / diameter),
            "axis_thickness": float(axis / diameter), "diameter": float(diameter)}


def relax(kind: str, v: float, maxh: float, rho: float, t_end: float, stall: float) -> dict:
    """Relax to stationarity: stop when U_H fell by less than ``stall`` (relative) over the last 5 time units
    (the discrete equilibrium keeps an O(h²) spurious flow, so the speed does not go to 0)."""
    from lipidflow.build import build_simulation
    from lipidflow.config import parse_config

    cfg = parse_config(config(kind, v, maxh, rho, t_end))
    sim = build_simulation(cfg)
    t0 = time.perf_counter()
    hist = [(0.0, sim.diagnostics["U_H"])]
    while not sim.done:
        sim.step()
        t, U = sim.clock.t, sim.diagnostics["U_H"]
        hist.append((t, U))
        old = [u for (tt, u) in hist if tt <= t - 5.0]
        if old and old[-1] - U < stall * U:
            break
    d = sim.diagnostics
    A = d["area"]
    RA = math.sqrt(A / (4 * math.pi))
    out = {"kind": kind, "v": v, "maxh": maxh, "rho": rho, "t": sim.clock.t, "steps": sim.clock.step,
           "ndofs": sim.stepper.fes.ndof, "wall_s": time.perf_counter() - t0, "e": d["U_H"] / (8 * math.pi * KAPPA),
           "reduced_volume": d["reduced_volume"], "volume_drift": d["volume_drift"],
           "area_drift": A / sim.state.A0 - 1, "max_speed": d["max_speed"],
           "pressure_reduced": d["pressure_jump"] * RA**3 / KAPPA,
           "max_energy_increase": sim.ledger.max_increase, **shape_measures(sim.surface)}
    return out


def report(results: dict) -> str:
    """The markdown table of validation/vesicle_equilibria.md from the JSON results. e_ref(v_h) is the reference
    at the run's final reduced volume v_h (the mesh's spheroid and the area drift shift v by ~2e-5), by
    de/dv = p/6 (the reference's identity Δp R_A³/κ = 6 de/dv)."""
    from axisymmetric_reference import reference

    rows = ["| case | ρ | maxh | DOFs | t | steps | wall (s) | e | e_ref(v_h) | rel. error | gyr. aspect (ref) | "
            "axis thickness/D (ref) | ΔpR_A³/κ (ref) | final \|V/V⁰ − 1\| | area drift |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    order = sorted(results.values(), key=lambda r: (r["kind"] != "prolate", -r["v"], r["rho"], -r["maxh"]))
    for r in order:
        ref = reference(r["kind"], r["v"])
        e_ref = ref["e"] + ref["pressure"] / 6 * (r["reduced_volume"] - r["v"])
        rows.append(f"| {r['kind']} v = {r['v']:g} | {r['rho']:g} | {r['maxh']:g} | {r['ndofs']} | {r['t']:.1f} | "
                    f"{r['steps']} | {r['wall_s']:.0f} | {r['e']:.6f} | {e_ref:.6f} | {r['e'] / e_ref - 1:+.1e} | "
                    f"{r['gyration_aspect']:.4f} ({r['gyration_aspect_ref']:.4f}) | "
                    f"{r['axis_thickness']:.4f} ({r['axis_thickness_ref']:.4f}) | "
                    f"{r['pressure_reduced']:.3f} ({ref['pressure']:.3f}) | {abs(r['volume_drift']):.0e} | "
                    f"{r['area_drift']:+.0e} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maxh", default="0.3,0.2,0.15")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--rho", default="0")
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--stall", type=float, default=2e-6)
    ap.add_argument("--out", default=str(HERE / "vesicle_equilibria.json"))
    ap.add_argument("--report", action="store_true", help="only print the markdown table of the JSON results")
    a = ap.parse_args(argv)
    if a.report:
        print(report(json.loads(Path(a.out).read_text())))
        return 0
    from axisymmetric_reference import generating_curve, reference

    path = Path(a.out)
    results = json.loads(path.read_text()) if path.exists() else {}
    for case in a.cases.split(","):
        kind, v = case.split(":")
        ref = reference(kind, float(v))
        for rho in (float(x) for x in a.rho.split(",")):
            for maxh in (float(x) for x in a.maxh.split(",")):
                r = relax(kind, float(v), maxh, rho, a.t_end, a.stall)
                r["e_ref"], r["aspect_ref"], r["pressure_ref"] = ref["e"], ref["aspect"], ref["pressure"]
                r["axis_thickness_ref"] = ref["pole_thickness_over_diameter"]
                r["gyration_aspect_ref"] = gyration_aspect_curve(generating_curve(kind, float(v), 2000))
                r["e_rel_err"] = r["e"] / ref["e"] - 1
                results[f"{kind}:{v}:rho={rho:g}:maxh={maxh:g}"] = r
                print(f"{kind:8s} v={v:5s} rho={rho:g} maxh={maxh:<5g} ndofs={r['ndofs']:6d} t={r['t']:6.2f} "
                      f"steps={r['steps']:4d} e={r['e']:.5f} (ref {ref['e']:.5f}, {100 * r['e_rel_err']:+.3f} %) "
                      f"gyr={r['gyration_aspect']:.4f} (ref {r['gyration_aspect_ref']:.4f}) "
                      f"aspect={r['aspect']:.4f} (ref {ref['aspect']:.4f}) "
                      f"p={r['pressure_reduced']:.3f} (ref {ref['pressure']:.3f}) |V drift|={abs(r['volume_drift']):.1e} "
                      f"speed={r['max_speed']:.1e} wall={r['wall_s']:.0f}s", flush=True)
                path.write_text(json.dumps(results, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
