"""BGN tangential mesh redistribution and the weak mean curvature (docs/numerics.md §5)."""
from __future__ import annotations

import ngsolve as ngs

from ..geometry.surfaces import Surface
from . import quadrature
from .spaces import vector_p2
from .surface_ops import G, div_C

__all__ = ["BGNPass", "bgn_pass", "redistribute_mesh", "weak_mean_curvature"]


class BGNPass:
    """One BGN pass with V = 0 on the current surface, without moving it: (H, d) of
    (H ν, Y) + (G(d), G(Y)) = −(Div_C Y, 1), (d·ν, ψ) = 0 (docs/numerics.md §5). The forms are built once and
    reassembled on the surface as it is at each call (the mesh motions call it every step, with a reusing
    ``solver``: an object with ``solve(mat, rhs, sol)``; None: a direct factorisation per call)."""

    def __init__(self, surface: Surface, Xs, Ss, inverse: str = "pardiso", solver=None):
        self.fes = fes = ngs.FESpace([Ss, Xs])
        (H, d), (psi, Y) = fes.TnT()
        nu, dS = surface.normal, surface.ds(quadrature.SYSTEM)
        self.a = ngs.BilinearForm(fes)
        self.a += (H * ngs.InnerProduct(nu, Y) + ngs.InnerProduct(G(d), G(Y))).Compile() * dS
        self.a += (ngs.InnerProduct(d, nu) * psi).Compile() * dS
        self.f = ngs.LinearForm(fes)
        self.f += (-div_C(Y)).Compile() * dS
        self.sol = ngs.GridFunction(fes)
        self.inverse, self.solver = inverse, solver

    def solve(self):
        """(H, d) on the current surface: the components of one GridFunction (overwritten by the next call)."""
        with ngs.TaskManager():
            self.a.Assemble()
            self.f.Assemble()
            if self.solver is None:
                self.sol.vec.data = self.a.mat.Inverse(self.fes.FreeDofs(), inverse=self.inverse) * self.f.vec
            else:
                self.solver.solve(self.a.mat, self.f.vec, self.sol.vec)
        return self.sol.components[0], self.sol.components[1]


def bgn_pass(surface: Surface, Xs, Ss, inverse: str = "pardiso"):
    """One BGN pass with V = 0 (:class:`BGNPass`), returned as new GridFunctions (H, d)."""
    Hc, dc = BGNPass(surface, Xs, Ss, inverse).solve()
    H = ngs.GridFunction(Ss, "H")
    H.vec.data = Hc.vec
    d = ngs.GridFunction(Xs, "d")
    d.vec.data = dc.vec
    return H, d


def redistribute_mesh(surface: Surface, Xs, Ss, inverse: str = "pardiso", move: bool = True):
    """One BGN pass with V = 0 (:func:`bgn_pass`); then X += d (if ``move``).

    Returns H: the curvature the time steps' (F3) assigns to the current surface. docs/numerics.md §5.
    """
    H, d = bgn_pass(surface, Xs, Ss, inverse)
    if move:
        surface.move(d.vec)
    return H


def weak_mean_curvature(surface: Surface, Ss: ngs.FESpace, inverse: str = "pardiso") -> ngs.GridFunction:
    """The L²-projection of κ·ν where (κ, Y) = −(∇_C X, ∇_C Y) = −(Div_C Y, 1) (docs/numerics.md §5).

    Not the solver's H⁰ (that is the (F3) curvature of :func:`redistribute_mesh`); kept for the convergence
    tests and the U_H(0) study."""
    mesh = surface.mesh
    Xs = vector_p2(mesh)
    dS = surface.ds(quadrature.SYSTEM)
    k, Y = Xs.TnT()
    m = ngs.BilinearForm(ngs.InnerProduct(k, Y) * dS).Assemble()
    r = ngs.LinearForm(-div_C(Y) * dS).Assemble()
    kv = ngs.GridFunction(Xs)
    kv.vec.data = m.mat.Inverse(Xs.FreeDofs(), inverse=inverse) * r.vec
    h, psi = Ss.TnT()
    ms = ngs.BilinearForm(h * psi * dS).Assemble()
    rs = ngs.LinearForm(ngs.InnerProduct(kv, surface.normal) * psi * dS).Assemble()
    H = ngs.GridFunction(Ss)
    H.vec.data = ms.mat.Inverse(Ss.FreeDofs(), inverse=inverse) * rs.vec
    return H
