"""The sub-step of a model's extra scalar fields (β), solved before the fluid step on the surface Γ̃ the step is
assembled on (docs/numerics.md §4, §15.2 (B0)): one class for every scheme."""
from __future__ import annotations

import ngsolve as ngs

from ..discretization import quadrature
from ..discretization.surface_ops import grad_s
from ..models.base import ScalarField

__all__ = ["ScalarFieldStep"]


class ScalarFieldStep:
    r"""Find φ = φ^{n+1} ∈ P2 with, for all ψ ∈ P2 (eq. full_R3_mol / BE_mol for φ = β; §4, §15.2 (B0)):

    .. math:: m(∂_τφ, ψ) + m(∇φ·\tilde w, ψ) + L(∇φ, ∇ψ) − (g(φ^*; \tilde H, K_h(\tilde Γ)) φ, ψ) = 0,

    ∂_τφ = (α₀φ + α₁φ^n + …)/τ the scheme's difference quotient, w̃, H̃ the extrapolations of the mesh-relative
    velocity and the curvature (Euler: w^n = V^n − d^n/τ_{n−1}, H^n on Γ_h^n), m, L, g from the model's
    :class:`~lipidflow.models.base.ScalarField` (for β: m = M + υξ²/2, L, g of the paper's tables). The reaction is
    linearised about φ^* = φ̃ (the extrapolation; φ^n for Euler) in the first of ``iterations`` Picard passes and
    about the latest iterate in the following ones. K_h is the distributional Gauss curvature. φ is never clipped.
    """

    def __init__(self, spec: ScalarField, step, iterations: int = 1):
        self.spec, self.step, self.iterations = spec, step, int(iterations)
        st, space, tau, c = step.state, step.Ss, step.tau, step.coef
        self.solver = step.linear_solver.spawn()
        self.phi = st.fields[spec.name]
        self.phi_n = step.current[spec.name]                        # φ^n (a copy: φ is solved in place)
        self.phi_lag = ngs.GridFunction(space, f"{spec.name}_lag")  # φ^* of the Picard iteration
        m, L = spec.mobility, spec.diffusion
        self.w = step.extrapolated("w")
        b, psi = space.TnT()
        dS = st.surface.ds(quadrature.SYSTEM)
        self.a = ngs.BilinearForm(space)
        self.a += (m * c["a0"] / tau * b * psi + m * ngs.InnerProduct(grad_s(b), self.w) * psi).Compile() * dS
        if L:
            self.a += (L * ngs.InnerProduct(grad_s(b), grad_s(psi))).Compile() * dS
        if spec.reaction is not None:
            g = spec.reaction(self.phi_lag, step.extrapolated("H"), st.K)
            self.a += (-g * b * psi).Compile() * dS
        self.f = ngs.LinearForm(space)
        self.f += (-m / tau * step.known(spec.name) * psi).Compile() * dS

    def solve(self) -> None:
        """φ^n → φ^{n+1}, in place in ``state.fields[name]`` (φ^n is the stepper's copy)."""
        self.phi_lag.vec.data = self.step.extrapolation_vector(self.spec.name)
        for _ in range(self.iterations):
            with ngs.TaskManager():
                self.a.Assemble()
                self.f.Assemble()
                self.solver.solve(self.a.mat, self.f.vec, self.phi.vec)
            self.phi_lag.vec.data = self.phi.vec

    def rate(self):
        """φ̇^{n+1} = ∂_τφ^{n+1} + ∇φ^{n+1}·w̃ (docs/numerics.md §8)."""
        step = self.step
        return (step.coef["a0"] * self.phi + step.known(self.spec.name)) / step.tau + ngs.InnerProduct(grad_s(self.phi), self.w)

    def rate_dissipation(self) -> float:
        """The field's part of D, c‖φ̇‖² on Γ̃ (β: (3/4)(2M + υξ²)‖β̇‖² = (3/2) m_β ‖β̇‖², section energy_rate)."""
        if not self.spec.dissipation:
            return 0.0
        bd = self.rate()
        return self.spec.dissipation * float(self.step.state.surface.integrate(bd * bd, quadrature.DIAGNOSTIC))
