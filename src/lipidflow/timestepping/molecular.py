"""β-step of the operator splitting (NUMERICS.md §4): the molecular equation on Γ_h^n, solved first."""
from __future__ import annotations

import numpy as np
import ngsolve as ngs

from ..discretization.surface_ops import grad_s

__all__ = ["MolecularStep"]


class MolecularStep:
    r"""Find β = β^{n+1} ∈ P2 with, for all ψ ∈ P2 (eq. full_R3_mol / BE_mol, one Picard step per iteration):

    .. math:: \frac{m_β}{τ}(β, ψ) + m_β(∇β·w^n, ψ) + L(∇β, ∇ψ) − (g(β^*; H^n, K_h^n) β, ψ) = \frac{m_β}{τ}(β^n, ψ),

    m_β = M + υξ²/2, w^n = V^n − d^n/τ, β^* = β^n in the first iteration and the latest iterate in the
    following ones (``iterations`` > 1). K_h is the distributional Gauss curvature. β is never clipped.
    """

    def __init__(self, stepper, iterations: int = 1, order: int = 6):
        self.st, self.iterations = stepper, int(iterations)
        model, s = stepper.model, stepper.surface
        Ss = stepper.Ss
        self.beta_n = ngs.GridFunction(Ss, "beta_n")      # β^n
        self.beta_lag = ngs.GridFunction(Ss, "beta_lag")  # β^* of the Picard iteration
        tau, m, L = stepper.tau, model.m_beta, model.L
        self.w = stepper.Vn - stepper.dn / stepper.tau_prev
        b, psi = Ss.TnT()
        g = model.molecular_g(self.beta_lag, stepper.Hn, stepper.gauss.K)
        dS = s.ds(order)
        self.a = ngs.BilinearForm(Ss)
        self.a += (m / tau * b * psi + m * ngs.InnerProduct(grad_s(b), self.w) * psi).Compile() * dS
        if L:
            self.a += (L * ngs.InnerProduct(grad_s(b), grad_s(psi))).Compile() * dS
        self.a += (-g * b * psi).Compile() * dS
        self.f = ngs.LinearForm(Ss)
        self.f += (m / tau * self.beta_n * psi).Compile() * dS
        self.order = order

    def solve(self) -> dict:
        """β^n → β^{n+1} (stored in ``stepper.beta``); returns the Picard increments."""
        st = self.st
        self.beta_n.vec.data = st.beta.vec
        self.beta_lag.vec.data = st.beta.vec
        incs = []
        for _ in range(self.iterations):
            with ngs.TaskManager():
                self.a.Assemble()
                self.f.Assemble()
                st.beta.vec.data = self.a.mat.Inverse(st.Ss.FreeDofs(), inverse=st.inverse) * self.f.vec
            diff = st.beta.vec - self.beta_lag.vec
            incs.append(float(np.sqrt(st.surface.integrate((st.beta - self.beta_lag) ** 2, 6))))
            del diff
            self.beta_lag.vec.data = st.beta.vec
        return {"picard_increments": incs}

    def beta_dot(self):
        """β̇^{n+1} = (β^{n+1} − β^n)/τ + ∇β^{n+1}·w^n (NUMERICS.md §8)."""
        st = self.st
        return (st.beta - self.beta_n) / st.tau + ngs.InnerProduct(grad_s(st.beta), self.w)

    def rate_dissipation(self) -> float:
        """The β-rate part of D: (3/4)(2M + υξ²) ‖β̇‖² = (3/2) m_β ‖β̇‖² (section energy_rate), on Γ_h^n."""
        bd = self.beta_dot()
        return 1.5 * self.st.model.m_beta * float(self.st.surface.integrate(bd * bd, 8))

    def accept(self) -> None:
        """Nothing to do: β^{n+1} already lives in ``stepper.beta`` (the DOF vector is lifted to Γ_h^{n+1})."""
