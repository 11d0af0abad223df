"""Embedded local-error estimate of a time step (docs/numerics.md §15.3): the Milne device.

After a step of order k (1: Euler, 2: BDF2) of size τ = τ_n, the solution q^{n+1} is compared with the
extrapolation q̂ of degree k through q^n, …, q^{n−k} (free: no extra solve). With the error constants of the two
(C_c of the corrector, C_p of the extrapolation, both multiplying q^{(k+1)}),

    LTE ≈ C_c/(C_c + C_p) (q^{n+1} − q̂),   C_c/(C_c + C_p) = τ/(2τ + τ₁)               (k = 1),
                                                            τ/(τ + α₀(τ + τ₁ + τ₂))   (k = 2),

τ₁ = τ_{n−1}, τ₂ = τ_{n−2}, α₀ = (1 + 2ω)/(1 + ω). The quantities are the position X (its normal component: the
tangential node motion is a parametrisation), the extra fields φ (β) and, for BDF2 with ρ > 0, the velocity V, but
only once the extrapolation uses no level older than V² (from the 5th step after a (re)start on): V¹ satisfies the
constraint Div_C V = r_A on Γ⁰, not on Γ¹, so the V history jumps in its first step by an amount independent of τ
(measured on the paper experiment: the V estimate of step 2 was 2.1e-3 / 1.5e-3 / 1.5e-3 at τ = 1e-3 / 1e-5 / 1e-7,
which drove τ to dt_min when V counted from the start). Without V the estimate is too lax for inertial runs (NSH,
maxh 0.3, t ≤ 1: tol 1e-4 gave a 3.1 % error; docs/numerics.md §15.3). The area feedback's drift/τ term
gives the V estimate a part that does not shrink with τ; AdaptiveDt accepts a retry whose estimate stalls.
With the Euler scheme only X·ν: BGN's tangential node motion is not smooth in time (§15.1), so the nodal
histories of V and φ are not either (with V and β in the estimate, tol 1e-4 on the inertial l = 2 mode rejected
858 of 1982 steps). The error of a step is

    err = max_q ‖LTE_q‖_{L²(Γ^{n+1})} / (√A · s_q),   s_X = R₀,  s_V = RMS(V^{n+1}) + R₀,  s_φ = RMS(φ^{n+1}) + 10⁻³,

R₀ = √(A₀/4π): a relative RMS error per step (the controller compares it with ``time.tol``).
"""
from __future__ import annotations

import math

import numpy as np
import ngsolve as ngs

from ..discretization import quadrature
from .schemes import BDF1, BDF2

__all__ = ["LocalErrorEstimator", "extrapolation_weights", "milne_factor"]


def extrapolation_weights(taus: list[float]) -> list[float]:
    """Weights l_i of q̂(t^{n+1}) = Σ l_i q^{n−i} (Lagrange extrapolation through len(taus) + 1 points);
    ``taus`` = [τ_n, τ_{n−1}, …]: the step to t^{n+1} first."""
    nodes = np.cumsum([0.0, *taus[1:]])      # t^n − t^{n−i}, i = 0..k
    t = -taus[0]                              # t^n − t^{n+1}
    out = []
    for i, ti in enumerate(nodes):
        w = 1.0
        for j, tj in enumerate(nodes):
            if j != i:
                w *= (t - tj) / (ti - tj)
        out.append(w)
    return out


def milne_factor(order: int, taus: list[float]) -> float:
    """C_c/(C_c + C_p) of the BDF scheme of ``order`` (1 Euler, 2 BDF2), ``taus`` = [τ_n, τ_{n−1}(, τ_{n−2})]."""
    return _BDF[order].milne_factor(taus)


_BDF = {1: BDF1(), 2: BDF2()}   # the lower member estimates a step one level short of the history

V_START = 2    # the oldest level V may be extrapolated from: V¹ is off the constraint of Γ¹ (module docstring)


class LocalErrorEstimator:
    """Keeps q^n, …, q^{n−k} (and the step sizes) of X, V (ρ > 0) and the extra fields, and after each step
    estimates its local error (the module docstring). ``begin()`` before the step, ``finish(τ)`` after it
    returns err: None in the first step (no history); the second BDF2 step uses the order-1 estimate."""

    def __init__(self, stepper, nodal_fields: bool = True):
        self.stepper, self.scheme = stepper, stepper.scheme
        self.order = self.scheme.order
        st, s = stepper.state, stepper.surface
        self.surface = s
        self.current = {"X": s.displacement}
        if nodal_fields:    # False for motions whose tangential node motion makes nodal histories rough
            if stepper.model.rho > 0:
                self.current["V"] = st.V     # counted only from V² on (V_START; module docstring)
            self.current.update(st.fields)
        self.levels = {name: [ngs.GridFunction(gf.space) for _ in range(self.order + 1)]
                       for name, gf in self.current.items()}    # [q^n, q^{n−1}, …, q^{n−k}]
        self.taus: list[float] = []                            # [τ_{n−1}, τ_{n−2}, …] of the stored levels
        self.done = 0                                          # steps finished since the (re)start
        self.diff = {name: ngs.GridFunction(gf.space) for name, gf in self.current.items()}
        self.last: float | None = None
        self.parts: dict[str, float] = {}                      # err per quantity of the last step

    def reset(self) -> None:
        """No history (at the initial state)."""
        self.taus, self.done, self.last = [], 0, None

    def levels_to_carry(self) -> dict:
        """The stored levels, for a reparametrisation to carry to the new nodes (the positions as their
        differences from X^n: those are fields on Γ^n; :meth:`carried` adds the new X^n back)."""
        out, D = {}, self.surface.displacement
        self._position_diffs = []
        for name, lv in self.levels.items():
            for i, gf in enumerate(lv):
                if name == "X":
                    diff = ngs.GridFunction(gf.space)
                    diff.vec.data = gf.vec - D.vec
                    self._position_diffs.append((gf, diff))
                    gf = diff
                out[f"err_{name}_{i}"] = gf
        return out

    def carried(self) -> None:
        for gf, diff in self._position_diffs:
            gf.vec.data = diff.vec + self.surface.displacement.vec
        self._position_diffs = []

    def begin(self) -> None:
        """Store q^n as level 0 (shifting the older ones), before the step."""
        for name, gf in self.current.items():
            lv = self.levels[name]
            for i in range(len(lv) - 1, 0, -1):
                lv[i].vec.data = lv[i - 1].vec
            lv[0].vec.data = gf.vec

    def finish(self, tau: float) -> float | None:
        """err of the step just taken (size τ), then the step sizes shift."""
        k = self.order
        err = None
        filled = min(self.done + 1, k + 1)                     # levels stored: q^n, …, q^{n−filled+1}
        if filled >= k + 1 or (k > 1 and filled == k):
            # one level short (the second BDF2 step): the order-(k−1) estimate, conservative
            k = min(k, filled - 1) if filled <= k else k
            taus = [tau, *self.taus[:k]]
            wts = extrapolation_weights(taus)
            fac = (self.scheme if k == self.order else _BDF[k]).milne_factor(taus)
            s = self.surface
            area = s.area()
            R0 = math.sqrt(self.stepper.state.A0 / (4 * math.pi))
            nu = s.normal
            err = 0.0
            self.parts = {}
            for name, gf in self.current.items():
                if name == "V" and self.done - k < V_START:
                    continue
                dv = self.diff[name].vec
                dv.data = gf.vec
                for w, lv in zip(wts, self.levels[name]):
                    dv.data -= w * lv.vec
                diff = self.diff[name]
                if name == "X":
                    num = s.integrate(ngs.InnerProduct(diff, nu) ** 2, quadrature.DIAGNOSTIC)
                    scale = R0
                else:
                    num = s.integrate(ngs.InnerProduct(diff, diff), quadrature.DIAGNOSTIC)
                    rms = math.sqrt(max(s.integrate(ngs.InnerProduct(gf, gf), quadrature.DIAGNOSTIC), 0.0) / area)
                    scale = rms + (R0 if name == "V" else 1e-3)
                self.parts[name] = fac * math.sqrt(max(num, 0.0) / area) / scale
                err = max(err, self.parts[name])
        self.taus = [tau, *self.taus][: self.order]
        self.done += 1
        self.last = err
        return err

    # restart: the history is part of the stepper's state arrays
    def arrays(self) -> dict:
        out = {f"err_{name}_{i}": np.array(gf.vec.FV().NumPy()) for name, lv in self.levels.items()
               for i, gf in enumerate(lv)}
        filled = min(self.done, self.order + 1)                # levels after the step (kept for the format)
        out["err_scalars"] = np.array([float(filled), *self.taus, *([0.0] * (self.order - len(self.taus)))])
        out["err_ntaus"] = np.array([len(self.taus)])
        out["err_done"] = np.array([self.done])
        return out

    def load(self, arrays: dict) -> None:
        for name, lv in self.levels.items():
            for i, gf in enumerate(lv):
                gf.vec.FV().NumPy()[:] = arrays[f"err_{name}_{i}"]
        sc = arrays["err_scalars"]
        self.taus = [float(x) for x in sc[1:1 + int(arrays["err_ntaus"][0])]]
        # checkpoints from before err_done: count the stored levels, and V as clean (at least order + 1 steps old)
        self.done = int(arrays["err_done"][0]) if "err_done" in arrays else int(sc[0]) + V_START
