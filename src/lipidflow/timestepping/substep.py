"""Sub-steps of the operator splitting: a model's extra scalar fields (β), solved first on Γ_h^n (docs/numerics.md §4)."""
from __future__ import annotations

import ngsolve as ngs

from ..discretization import quadrature
from ..discretization.state import State
from ..discretization.surface_ops import grad_s
from ..models.base import ScalarField
from .linsolve import make_linear_solver

__all__ = ["ScalarFieldStep"]


class ScalarFieldStep:
    r"""Find φ = φ^{n+1} ∈ P2 with, for all ψ ∈ P2 (eq. full_R3_mol / BE_mol for φ = β; one Picard step per
    iteration):

    .. math:: \frac{m}{τ}(φ, ψ) + m(∇φ·w^n, ψ) + L(∇φ, ∇ψ) − (g(φ^*; H^n, K_h^n) φ, ψ) = \frac{m}{τ}(φ^n, ψ),

    m, L, g from the model's :class:`~lipidflow.models.base.ScalarField` (for β: m = M + υξ²/2, L, g of the
    paper's tables), w^n = V^n − d^n/τ_{n−1}, φ^* = φ^n in the first iteration and the latest iterate in the
    following ones (``iterations`` > 1). K_h is the distributional Gauss curvature. φ is never clipped.
    """

    def __init__(self, spec: ScalarField, state: State, space, tau: ngs.Parameter, tau_prev: ngs.Parameter,
                 inverse: str, iterations: int = 1, solver=None):
        self.spec, self.state, self.space = spec, state, space
        self.tau, self.inverse, self.iterations = tau, inverse, int(iterations)
        self.solver = solver if solver is not None else make_linear_solver("fresh", inverse)
        self.phi = state.fields[spec.name]
        self.phi_n = ngs.GridFunction(space, f"{spec.name}_n")      # φ^n
        self.phi_lag = ngs.GridFunction(space, f"{spec.name}_lag")  # φ^* of the Picard iteration
        m, L = spec.mobility, spec.diffusion
        self.w = state.V - state.d / tau_prev
        b, psi = space.TnT()
        dS = state.surface.ds(quadrature.SYSTEM)
        self.a = ngs.BilinearForm(space)
        self.a += (m / tau * b * psi + m * ngs.InnerProduct(grad_s(b), self.w) * psi).Compile() * dS
        if L:
            self.a += (L * ngs.InnerProduct(grad_s(b), grad_s(psi))).Compile() * dS
        if spec.reaction is not None:
            g = spec.reaction(self.phi_lag, state.H, state.K)
            self.a += (-g * b * psi).Compile() * dS
        self.f = ngs.LinearForm(space)
        self.f += (m / tau * self.phi_n * psi).Compile() * dS

    def solve(self) -> None:
        """φ^n → φ^{n+1}, in place in ``state.fields[name]``."""
        self.phi_n.vec.data = self.phi.vec
        self.phi_lag.vec.data = self.phi.vec
        for _ in range(self.iterations):
            with ngs.TaskManager():
                self.a.Assemble()
                self.f.Assemble()
                self.solver.solve(self.a.mat, self.f.vec, self.phi.vec)
            self.phi_lag.vec.data = self.phi.vec

    def rate(self):
        """φ̇^{n+1} = (φ^{n+1} − φ^n)/τ + ∇φ^{n+1}·w^n (docs/numerics.md §8)."""
        return (self.phi - self.phi_n) / self.tau + ngs.InnerProduct(grad_s(self.phi), self.w)

    def rate_dissipation(self) -> float:
        """The field's part of D, c‖φ̇‖² on Γ_h^n (β: (3/4)(2M + υξ²)‖β̇‖² = (3/2) m_β ‖β̇‖², section energy_rate)."""
        if not self.spec.dissipation:
            return 0.0
        bd = self.rate()
        return self.spec.dissipation * float(self.state.surface.integrate(bd * bd, quadrature.DIAGNOSTIC))
