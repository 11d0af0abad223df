"""Which term of the discrete energy balance is the energy residual's space error? (issue 21; docs/numerics.md §8)

    cd validation && ../.venv/bin/python energy_residual_parts.py          # writes energy_residual_parts.md

Backward Euler (the fluid system is assembled on Γ_h^n itself, so every term below is evaluated exactly where the
step's equations live), NSH paper experiment, t ≤ 0.05 (the early phase where |r| peaks), small fixed τ. Testing
(F1) with W = V^{n+1} gives, on Γ_h^n, the identity K + B + D + (p̃, Div_C V) = 0 with

* K = ρ/τ (V^{n+1} − V^n, V^{n+1}) + ρ (G(V^{n+1}) w^n, V^{n+1})   (inertia and ALE convection),
* B = −κ (H^{n+1} II^n, G(V^{n+1})) − κ (∇H^{n+1}, n(V^{n+1}))      (the bending work, H₀ = 0).

The reported residual r = ∂_τE_kin + ∂_τU_H + D therefore splits exactly (up to the assembly's quadrature) as

    r = r_kin + r_bend + r_area,   r_kin = ∂_τE_kin − K,  r_bend = ∂_τU_H − B,  r_area = −(p̃, Div_C V^{n+1}),

and r_bend contains the reparametrisation power P_w = −DU_h[w^{n+1}]: the rate at which the discrete U_H changes
when the nodes slide along w = V − V_o (the mesh-relative, essentially tangential velocity), a pure space error
(the continuous U_H is invariant under reparametrisation). P_w is evaluated by a central difference of the
motion's own curvature functional U_h(X) = κ/2 ∫ H_h[X]² (H_h[X] from ``motion.initial_curvature``), step ε = 1e-4.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import ngsolve as ngs
import numpy as np

import lipidflow
from lipidflow.discretization import quadrature
from lipidflow.discretization.surface_ops import G, div_C, grad_s, n_of
from lipidflow.io.files import atomic_write_text

from time_accuracy_motions import CACHE, config

HERE = Path(__file__).resolve().parent
KAPPA, RHO, T_END = 0.2, 1.0, 0.05
COLS = ("t", "r", "D", "identity", "r_kin", "r_bend", "r_area", "P_w")


def run(maxh: float, motion: str, tau: float) -> np.ndarray:
    """Rows of COLS, one per step."""
    cfg = config("nsh", maxh, t_end=T_END, time={"scheme": "euler", "adaptive": False, "dt": tau},
                 mesh={"motion": motion}, constraints={"area_relaxation_time": 0.0})
    sim = lipidflow.build_simulation(lipidflow.parse_config(cfg))
    stp = sim.stepper
    s, st, Q = stp.surface, stp.state, quadrature.SYSTEM
    Vn, wn = ngs.GridFunction(stp.Xs), ngs.GridFunction(stp.Xs)
    Vn.vec.data, wn.vec.data = st.V.vec, stp.w.vec
    prev = {"E_kin": sim.row["E_kin"], "U_H": sim.row["U_H"]}

    def U_h() -> float:
        H = stp.motion.initial_curvature(s, stp.Xs, stp.Ss, stp.inverse)
        return KAPPA / 2 * float(s.integrate(H * H))

    def shifted(vec, factor) -> None:
        sh = vec.CreateVector()
        sh.data = factor * vec
        s.move(sh)

    rows = []

    def record(sim_) -> None:
        row, tau_n = sim_.row, sim_.row["dt"]
        V, H, p, w, eps = st.V, st.H, st.p, stp.w.vec, 1e-4
        shifted(w, eps)
        Up = U_h()
        shifted(w, -2 * eps)
        Um = U_h()
        shifted(w, eps)
        P_w = -(Up - Um) / (2 * eps)
        shifted(st.d.vec, -1.0)                                   # Γ_h^n, where the step was assembled
        nu, II = s.normal, s.shape_operator
        K = float(s.integrate(RHO / tau_n * ngs.InnerProduct(V - Vn, V) + RHO * ngs.InnerProduct(G(V) * wn, V), Q))
        B = float(s.integrate(-KAPPA * H * ngs.InnerProduct(II, G(V))
                              - KAPPA * ngs.InnerProduct(grad_s(H), n_of(V, nu)), Q))
        work_p = float(s.integrate(p * div_C(V), Q))
        shifted(st.d.vec, 1.0)
        D = row["dissipation"]
        rows.append((row["t"], row["energy_residual"], D, K + B + work_p + D,
                     (row["E_kin"] - prev["E_kin"]) / tau_n - K, (row["U_H"] - prev["U_H"]) / tau_n - B, -work_p, P_w))
        Vn.vec.data, wn.vec.data = st.V.vec, stp.w.vec
        prev.update(E_kin=row["E_kin"], U_H=row["U_H"])

    sim.add_callback(record)
    sim.run()
    return np.array(rows)


def cached(maxh: float, motion: str, tau: float) -> np.ndarray:
    f = CACHE / f"parts_nsh_h{maxh:g}_euler_{motion}_dt{tau:g}.npy"
    if f.exists():
        return np.load(f)
    a = run(maxh, motion, tau)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = f.with_suffix(".tmp.npy")
    np.save(tmp, a)
    tmp.replace(f)
    return a


def order(hs, values) -> float:
    return float(np.polyfit(np.log(hs), np.log(np.abs(values)), 1)[0])


def parts(a: np.ndarray) -> dict:
    """Means over t ∈ [0.01, 0.05] relative to the mean D, and the largest |r| (n ≥ 2) relative to the largest D."""
    sel = a[:, 0] > 0.01
    mD = a[sel, 2].mean()
    m = {c: a[sel, i].mean() / mD for i, c in enumerate(COLS)}
    m["rest"] = (a[sel, 5] - a[sel, 7]).mean() / mD
    m["max"] = np.abs(a[1:, 1]).max() / a[:, 2].max()
    m["identity"] = np.abs(a[:, 3]).max()
    return m


SHOWN = ("r", "r_kin", "r_bend", "P_w", "rest", "r_area")


def report(plan) -> str:
    out = ["## (m) the energy residual term by term (docs/numerics.md §8)", "",
           "Generated by `cd validation && ../.venv/bin/python energy_residual_parts.py` (the definitions are in its "
           "docstring). NSH paper experiment, backward Euler, fixed τ, t ≤ 0.05. Each part is its mean over "
           "t ∈ [0.01, 0.05] divided by the mean dissipation there; 'max |r|' is over the steps after the first, "
           "relative to the largest D; 'identity' is the largest |K + B + D + (p̃, Div_C V)| (0 up to the quadrature "
           "of the diagnostics, which is not the assembly's). The 'τ → 0' row of a mesh is the Richardson limit "
           "2·part(τ/2) − part(τ) of backward Euler's first-order time error: what remains there is space error.", "",
           "| motion | maxh | τ | r | r_kin | r_bend | of which P_w | r_bend − P_w | r_area | max r/max D | identity |",
           "|" + "---|" * 11]
    limits = {}
    for motion, maxh, taus in plan:
        ms = []
        for tau in taus:
            m = parts(cached(maxh, motion, tau))
            ms.append(m)
            out.append(f"| {motion} | {maxh:g} | {tau:g} | " + " | ".join(f"{m[c]:+.1%}" for c in SHOWN) +
                       f" | {m['max']:.1%} | {m['identity']:.2g} |")
            print(out[-1], flush=True)
        limits[motion, maxh] = lim = {c: 2 * ms[-1][c] - ms[-2][c] for c in SHOWN}
        out.append(f"| {motion} | {maxh:g} | **τ → 0** | " + " | ".join(f"**{lim[c]:+.1%}**" for c in SHOWN) + " | | |")
    out += ["", "Observed order in h of the τ → 0 limits (least-squares slope of log |part| against log maxh):", "",
            "| motion | r | r_kin | r_bend | P_w | r_bend − P_w | r_area |", "|" + "---|" * (len(SHOWN) + 1)]
    for motion in sorted({p[0] for p in plan}):
        hs = sorted(h for (mo, h) in limits if mo == motion)
        if len(hs) >= 2:
            out.append(f"| {motion} | " + " | ".join(f"{order(hs, [limits[motion, h][c] for h in hs]):.2f}"
                                                      for c in SHOWN) + " |")
    hs = sorted(h for (mo, h) in limits if mo == "area")
    fmt = lambda c: " / ".join(f"{limits['area', h][c]:+.1%}" for h in reversed(hs))   # noqa: E731
    at = " / ".join(f"{h:g}" for h in reversed(hs))
    out += ["", f"Reading (docs/numerics.md §8). With the area motion (default tangential relaxation) the τ → 0 "
            f"residual is a space error that falls with h ({fmt('r')} of D at maxh {at}); its main part is "
            f"r_bend − P_w ({fmt('rest')}): the bending work −κ(H II, G(V)) − κ(∇H, n(V)) of (F1) is not exactly the "
            "rate of the discrete κ/2 ∫H² along V (the continuous identity behind it holds for the exact H = tr II "
            "and its exact variation, which the discrete H of (B3) and II_h of the P2 surface satisfy only up to a "
            f"space error). The reparametrisation power P_w ({fmt('P_w')}) is smaller and of higher order; inertia "
            f"(r_kin: {fmt('r_kin')}) and the area feedback (r_area: {fmt('r_area')}) are small. With BGN, P_w "
            "dominates: BGN's tangential node motion is a fixed fraction of the tangential defect per *step* "
            "(§15.1), so it has no τ → 0 limit in the usual sense and its 'limits' here are not monotone in h."]
    return "\n".join(out)


PLAN = [(motion, maxh, (5e-4, 2.5e-4)) for motion in ("area", "bgn") for maxh in (0.3, 0.2, 0.15)]

if __name__ == "__main__":
    os.environ.setdefault("NGS_NUM_THREADS", "1")
    plan = [p for p in PLAN if not sys.argv[1:] or p[0] in sys.argv[1:]]
    text = report(plan)
    if not sys.argv[1:]:
        atomic_write_text(HERE / "energy_residual_parts.md", text + "\n")
    print(text)
