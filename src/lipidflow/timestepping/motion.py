"""Mesh motions as data (``[mesh] motion``; docs/numerics.md §15.1): how the nodes of Γ_h move, a choice of the
space discretisation independent of the time scheme. Each motion gives the mesh unknowns and their equations in
the one linear system of a step; every motion is available to every scheme.

The mesh unknown is e ∈ [P2]³ with X^{n+1} = X̃ + e (X̃ the extrapolated surface the step is assembled on) and
the scheme's mesh velocity ∂_τX^{n+1} = (α₀e + c)/τ, c the known part (``stepper.mesh_rhs``; c = 0 for Euler).
Both motions move the nodes normally with the material normal velocity, V_o·ν = V·ν; they differ tangentially:

* ``"bgn"`` (Barrett–Garcke–Nürnberg): (Hν, Y) + (∇X^{n+1}, ∇Y) = 0 for all Y ∈ [P2]³ — Δ_C X^{n+1} = Hν is normal,
  which fixes the tangential node motion (the paper's choice; today's Euler motion);
* ``"area"``: V_o = Π[(V·ν)ν + ∇φ] with Δ_C φ = −(V·ν) Div_C ν — Div_C V_o = 0, the mesh keeps the local area like
  the inextensible fluid without following its shear; the curvature equation is tested with normal fields ψN only.
  Optionally (``[mesh] tangential_relaxation`` = T_r) plus r/T_r, r the tangential displacement one BGN pass would
  make: the nodes relax toward BGN's distribution in time T_r, a function of the shape and so smooth in time.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import ngsolve as ngs

from ..discretization import quadrature
from ..discretization.redistribution import BGNPass, redistribute_mesh
from ..discretization.spaces import BND
from ..discretization.surface_ops import G, div_C, grad_s

from .linsolve import ReusingSolver
from .registry import Registry

__all__ = ["MeshMotion", "BGNMotion", "AreaMotion", "register_motion", "get_motion", "motion_names"]


class MeshMotion(ABC):
    """The mesh unknowns' spaces and weak equations. ``terms`` returns (lhs list, rhs) of the mesh rows."""

    name: str = ""
    #: the P2 normal field N of Γ̃ is needed (set by the stepper before each assembly)
    needs_normal_field: bool = False
    #: nodal histories of V and the fields are smooth in time (they may enter the local-error estimate)
    smooth_nodes: bool = True

    def extra_spaces(self, mesh, Ss) -> list:
        """Unknowns of the mesh equations besides e."""
        return []

    #: ∫ Div_C of the part of V_o that is not the material normal motion (set by ``prepare``): an area rate of the
    #: mesh the area feedback must not see as drift
    area_source: float = 0.0

    def prepare(self, step) -> None:
        """Called on Γ̃ before each assembly of the step's system (the explicit data of the mesh rows)."""

    def solvers(self) -> dict:
        """The motion's own linear solvers by name (their state is part of a checkpoint)."""
        return {}

    @abstractmethod
    def terms(self, step, V, H, e, psi, Y, nu, extra_trials=(), extra_tests=()):
        """The mesh rows for the trial functions (V, H, e, extra) tested with (ψ, Y, extra tests)."""

    def initial_curvature(self, surface, Xs, Ss, inverse: str) -> ngs.GridFunction:
        """H⁰: the curvature this motion's curvature equation assigns to Γ_h^0 (e = 0), so that step 1 has no
        spurious jump of U_H (docs/numerics.md §5). Default: (F3), the BGN curvature."""
        return redistribute_mesh(surface, Xs, Ss, inverse, move=False)


class BGNMotion(MeshMotion):
    """(F3) (Hν, Y) + (G(e), G(Y)) = −(Div_C Y, 1), (F4) (∂_τX·ν, ψ) = (V·ν, ψ) (docs/numerics.md §3, §5).

    Its tangential node motion is a fixed fraction of the tangential defect of Δ_C X per *step*, not a function of
    time: with any scheme the result is first order in τ (docs/numerics.md §15.1)."""

    name = "bgn"
    smooth_nodes = False   # measured (docs/numerics.md §15.3): nodal V, β histories too rough for the estimate

    def terms(self, step, V, H, e, psi, Y, nu, extra_trials=(), extra_tests=()):
        a0, tau, c = step.coef["a0"], step.tau, step.mesh_rhs
        lhs = [H * ngs.InnerProduct(nu, Y) + ngs.InnerProduct(G(e), G(Y)),
               (a0 * ngs.InnerProduct(e, nu) / tau - ngs.InnerProduct(V, nu)) * psi]
        rhs = -div_C(Y) - ngs.InnerProduct(c, nu) / tau * psi
        return lhs, rhs


class AreaMotion(MeshMotion):
    """(B3) (Hν, ψN) + (G(e), G(ψN)) = −(Div_C(ψN), 1); (B4) (∂_τX − (V·ν)ν − ∇φ − r/T, Y) = 0;
    (B6) (∇φ, ∇χ) − ((V·ν) Div_C ν, χ) + λ(1, χ) + μ(φ, 1) = 0 (docs/numerics.md §15.2).

    r (only with ``tangential_relaxation`` T_r set; else r = 0) is the displacement of one BGN pass with V = 0 on Γ̃
    (tangential: (r·ν, ψ) = 0), T = max(T_r, τ): the nodes relax toward the distribution BGN keeps. Without it the
    nodes only keep their local area; on coarse meshes they then drift into curved elements whose normals turn
    over (ν·N < 0 somewhere from t ≈ 0.24 in the paper experiment at maxh 0.5, which blows up at t ≈ 0.27; §15.1).
    r is explicit (extrapolated for BDF2), so T ≥ τ keeps it stable: for y' = −y/T the explicit extrapolation in
    BDF2 is stable for τ/T < 4/3, in Euler for τ/T < 2."""

    name = "area"
    needs_normal_field = True
    #: T_r of the tangential relaxation (None: off); ``[mesh] tangential_relaxation``, default 0.01 (§15.1)
    tangential_relaxation: float | None = 0.01

    def extra_spaces(self, mesh, Ss) -> list:
        return [Ss, ngs.NumberSpace(mesh, definedon=mesh.Boundaries(BND))]

    def terms(self, step, V, H, e, psi, Y, nu, extra_trials=(), extra_tests=()):
        a0, tau, c, N = step.coef["a0"], step.tau, step.mesh_rhs, step.N
        phi, lam = extra_trials
        chi, mu = extra_tests
        G_psiN = ngs.OuterProduct(N, grad_s(psi)) + psi * G(N)
        div_psiN = ngs.InnerProduct(grad_s(psi), N) + psi * div_C(N)
        Vn = ngs.InnerProduct(V, nu)
        div_nu = -ngs.Trace(step.surface.shape_operator)
        lhs = [H * ngs.InnerProduct(nu, N) * psi + ngs.InnerProduct(G(e), G_psiN),
               ngs.InnerProduct(a0 / tau * e - Vn * nu - grad_s(phi), Y),
               ngs.InnerProduct(grad_s(phi), grad_s(chi)) - Vn * div_nu * chi + lam * chi + mu * phi]
        rhs = -div_psiN - ngs.InnerProduct(c, Y) / tau
        if self.tangential_relaxation is not None:
            # r only steers the tangential node motion: 1e-7 of it is far below any tolerance, and the reusing
            # solver's GMRES then needs a few iterations per step (the matrix changes little from step to step)
            solver = ReusingSolver(step.inverse, residual_tol=1e-6, krylov_tol=1e-7)
            self._pass = BGNPass(step.surface, step.Xs, step.Ss, step.inverse, solver)
            self._rate = ngs.Parameter(0.0)
            self._r = ngs.GridFunction(step.Xs, "r_tangential")
            rhs = rhs + self._rate * ngs.InnerProduct(self._r, Y)
        return lhs, rhs

    def prepare(self, step) -> None:
        if self.tangential_relaxation is not None:
            self._r.vec.data = self._pass.solve()[1].vec
            self._rate.Set(1.0 / max(self.tangential_relaxation, step.dt))
            # r is tangential only weakly: it changes the discrete area by O(h^k)/T per unit time; left to the
            # per-step area rule, that would enter V as (drift)/τ, a floor of V's error estimate (tol 1e-5: τ → 1e-7)
            self.area_source = self._rate.Get() * float(step.surface.integrate(div_C(self._r)))

    def solvers(self) -> dict:
        return {"linsolve_motion": self._pass.solver} if self.tangential_relaxation is not None else {}

    def initial_curvature(self, surface, Xs, Ss, inverse: str) -> ngs.GridFunction:
        """(B3) with e = 0: (H ν·N, ψ) = −(Div_C(ψN), 1) for all ψ ∈ P2. The (F3) curvature differs by O(h²)
        (U_H(0) 20.578 vs 20.586 on the paper surface at maxh 0.3), a jump in step 1 that the energy residual saw
        as ΔU_H/τ₁ (docs/numerics.md §5)."""
        bnd = surface.mesh.Boundaries(BND)
        N = ngs.GridFunction(Xs)
        N.Set(surface.normal, definedon=bnd)
        h, psi = Ss.TnT()
        dS = surface.ds(quadrature.SYSTEM)
        a = ngs.BilinearForm(Ss)
        a += (h * psi * ngs.InnerProduct(surface.normal, N)).Compile() * dS
        f = ngs.LinearForm(Ss)
        f += (-(ngs.InnerProduct(grad_s(psi), N) + psi * div_C(N))).Compile() * dS
        H = ngs.GridFunction(Ss, "H")
        with ngs.TaskManager():
            a.Assemble()
            f.Assemble()
            H.vec.data = a.mat.Inverse(Ss.FreeDofs(), inverse=inverse) * f.vec
        return H


_REGISTRY = Registry("mesh.motion")


def register_motion(cls: type[MeshMotion]) -> type[MeshMotion]:
    """Register a :class:`MeshMotion` subclass under its ``name`` (``mesh.motion`` in the config)."""
    return _REGISTRY.register(cls)


def get_motion(name: str) -> MeshMotion:
    """An instance of the registered motion ``name``; KeyError naming the registered ones."""
    return _REGISTRY.get(name)


def motion_names() -> list[str]:
    return _REGISTRY.names()


register_motion(BGNMotion)
register_motion(AreaMotion)
