"""One ALE time step of the fluid + mesh system (NUMERICS.md §3, F1–F4), monolithic, on Γ_h^n."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import ngsolve as ngs

from ..discretization.surface_ops import G, div_C, grad_s, n_of
from ..geometry.surfaces import Surface
from ..geometry.curvature import DistributionalGaussCurvature
from ..models.base import Fields, Model, OrderParameterModel

__all__ = ["ALEStepper", "StepTimings", "SolveError"]

QUAD_ORDER = 6  # NUMERICS.md §6: quadrature degree ≥ 6 for the system (8 for diagnostics)


class SolveError(RuntimeError):
    """The linear solve failed or produced non-finite values."""


@dataclass
class StepTimings:
    assembly: float = 0.0
    factorization: float = 0.0
    solve: float = 0.0
    total: float = 0.0
    extras: dict = field(default_factory=dict)


class ALEStepper:
    r"""Fully discrete step n → n+1 of (F1)–(F4) (NUMERICS.md §3) for a model given as (σ, η) pairs.

    Unknowns (V, p̃, H, d) ∈ [P2]³ × P1 × P2 × [P2]³ on Γ_h^n, d = X^{n+1} − X^n:

    * (F1) ρ/τ(V − V^n, W) + ρ(G(V)w^n, W) + (p̃, Div_C W) + Σ_k [(σ_k, G(W)) + (η_k, n(W))] = 0,
      w^n = V^n − d^n/τ (lagged mesh velocity, §3.2);
    * (F2) (Div_C V, q) = ((A₀ − Aⁿ)/(τ Aⁿ), q)  (area feedback, §13);
    * (F3) (H ν, Y) + (G(d), G(Y)) = −(Div_C Y, 1)  (H ν = Δ_C X^{n+1}, BGN);
    * (F4) (d·ν, ψ)/τ − (V·ν, ψ) = 0  (normal mesh velocity = material normal velocity).

    For ρ = 0 the rigid motions form a kernel (§6): Lagrange multipliers enforce ∫V = 0 and, where no
    immobility damps rotations, ∫X × V = 0.
    """

    def __init__(self, model: Model, surface: Surface, dt: float, area_correction: bool = True,
                 inverse: str = "pardiso", beta_iterations: int = 1):
        self.model, self.surface = model, surface
        self.mesh = mesh = surface.mesh
        self.inverse = inverse
        self.area_correction = area_correction
        self.tau = ngs.Parameter(dt)
        self.tau_prev = ngs.Parameter(dt)  # τ of the previous step: V_o^n = d^n/τ_{n−1} (NUMERICS.md §12)
        self.area_rate = ngs.Parameter(0.0)  # (A₀ − Aⁿ)/(τ Aⁿ)
        bnd = mesh.Boundaries(".*")
        self.Xs = ngs.VectorH1(mesh, order=2)
        self.Qs = ngs.H1(mesh, order=1)
        self.Ss = ngs.H1(mesh, order=2)
        spaces = [self.Xs, self.Qs, self.Ss, self.Xs]
        rho = model.rho
        self.n_trans = 3 if rho == 0 else 0
        self.n_rot = 3 if (rho == 0 and model.rigid_rotations_free()) else 0
        spaces += [ngs.NumberSpace(mesh, definedon=bnd) for _ in range(self.n_trans + self.n_rot)]
        self.fes = ngs.FESpace(spaces)
        self.state = ngs.GridFunction(self.fes)
        self.Vn = ngs.GridFunction(self.Xs, "V")      # V^n
        self.dn = ngs.GridFunction(self.Xs, "d")      # d^n = X^n − X^{n−1}
        self.Hn = ngs.GridFunction(self.Ss, "H")      # H^n
        self.pn = ngs.GridFunction(self.Qs, "p")      # p̃^n (output only)
        self.has_beta = isinstance(model, OrderParameterModel)
        self.beta = ngs.GridFunction(self.Ss, "beta")     # β^{n+1} during a step, β^n between steps
        self.beta.Set(2.0 / 3.0, definedon=mesh.Boundaries(".*"))
        self.beta_rate = 0.0
        self.gauss = None
        if self.has_beta:
            self.gauss = DistributionalGaussCurvature(surface, self.Ss)   # K_h (Gauss–Bonnet consistent)
            from .molecular import MolecularStep

            self.molecular = MolecularStep(self, iterations=beta_iterations)
        self.A0 = surface.area()
        self.step_count = 0
        self._inv = None
        self._build_forms()

    # ------------------------------------------------------------------ forms
    def fields(self, V, H) -> Fields:
        s = self.surface
        beta = self.beta if self.has_beta else 2.0 / 3.0
        K = self.gauss.K if self.gauss is not None else None
        return Fields(V=V, H=H, nu=s.normal, P=s.projection, II=s.shape_operator, beta=beta, K=K)

    def _build_forms(self):
        s, m, tau = self.surface, self.model, self.tau
        rho = m.rho
        trials, tests = self.fes.TrialFunction(), self.fes.TestFunction()
        V, p, H, d = trials[:4]
        W, q, psi, Y = tests[:4]
        f = self.fields(V, H)
        nu = f.nu
        dS = s.ds(QUAD_ORDER)
        GW, nW = G(W), n_of(W, nu)
        w = self.Vn - self.dn / self.tau_prev
        # one integrator per term: NGSolve assembles small compiled integrands ~3x faster than one big sum
        lhs = [p * div_C(W) + div_C(V) * q]
        rhs = [-div_C(Y) + self.area_rate * q]
        if rho:
            lhs += [rho / tau * ngs.InnerProduct(V, W), rho * ngs.InnerProduct(G(V) * w, W)]
            rhs += [rho / tau * ngs.InnerProduct(self.Vn, W)]
        for stress in m.stresses():
            for (sig, eta), out, sign in ((stress.implicit(f), lhs, 1.0), (stress.explicit(f), rhs, -1.0)):
                term = None
                if sig is not None:
                    term = ngs.InnerProduct(sig, GW)
                if eta is not None:
                    term = ngs.InnerProduct(eta, nW) if term is None else term + ngs.InnerProduct(eta, nW)
                if term is not None:
                    out.append(sign * term)
        lhs.append(H * ngs.InnerProduct(nu, Y) + ngs.InnerProduct(G(d), G(Y)))          # (F3)
        lhs.append((ngs.InnerProduct(d, nu) / tau - ngs.InnerProduct(V, nu)) * psi)     # (F4)
        # rigid-motion multipliers (Stokes limit)
        mult_tr, mult_te = trials[4:], tests[4:]
        X = s.position
        for i in range(self.n_trans):
            lhs.append(mult_tr[i] * W[i] + mult_te[i] * V[i])
        if self.n_rot:
            XV, XW = ngs.Cross(X, V), ngs.Cross(X, W)
            for i in range(self.n_rot):
                lam, mu = mult_tr[self.n_trans + i], mult_te[self.n_trans + i]
                lhs.append(lam * XW[i] + mu * XV[i])
        self.a = ngs.BilinearForm(self.fes)
        for term in lhs:
            self.a += term.Compile() * dS
        self.f = ngs.LinearForm(self.fes)
        for term in rhs:
            self.f += term.Compile() * dS
    # ------------------------------------------------------------------ state
    @property
    def V(self):
        return self.state.components[0]

    @property
    def p(self):
        return self.state.components[1]

    @property
    def H(self):
        return self.state.components[2]

    @property
    def d(self):
        return self.state.components[3]

    def set_dt(self, dt: float) -> None:
        self.tau.Set(dt)

    @property
    def dt(self) -> float:
        return self.tau.Get()

    def initialize(self, velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0),
                   redistribute: int = 3, beta=2.0 / 3.0) -> None:
        """V^0 = a + ω × X, d^0 = 0, H^0 = weak curvature (NUMERICS.md §5).

        ``redistribute`` BGN passes (F3)+(F4) with V = 0 first move the nodes tangentially to the
        distribution the time steps maintain. H^0 is then the curvature (F3) itself assigns to Γ_h^0
        (a final pass without moving): the L²-projected weak curvature differs from it by O(h²)
        (U_H 20.49 vs 20.65 at maxh 0.3), which would appear as a spurious energy jump in step 1.
        """
        for _ in range(redistribute):
            redistribute_mesh(self.surface, self.Xs, self.Ss, self.inverse)
        H0 = redistribute_mesh(self.surface, self.Xs, self.Ss, self.inverse, move=False)
        X = self.surface.position
        V0 = ngs.CF(tuple(float(v) for v in velocity)) + ngs.Cross(ngs.CF(tuple(map(float, angular_velocity))), X)
        self.Vn.Set(V0, definedon=self.mesh.Boundaries(".*"))
        self.dn.vec[:] = 0.0
        self.Hn.vec.data = H0.vec
        self.beta.Set(beta, definedon=self.mesh.Boundaries(".*"))
        if self.gauss is not None:
            self.gauss.update()
        self.A0 = self.surface.area()

    def step(self) -> StepTimings:
        """Advance one step: assemble on Γ_h^n, solve, then move the mesh X^{n+1} = X^n + d."""
        t0 = time.perf_counter()
        s = self.surface
        extras = {}
        if self.has_beta and not self.model.freeze_beta:
            extras["beta_step"] = self.molecular.solve()   # β^{n+1} on Γ_h^n first (Lie splitting, §7)
            t0b = time.perf_counter()
            extras["t_beta"] = t0b - t0
            t0 = t0b
        if self.area_correction:
            An = s.area()
            self.area_rate.Set((self.A0 - An) / (self.dt * An))
        with ngs.TaskManager():
            self.a.Assemble()
            self.f.Assemble()
            t1 = time.perf_counter()
            try:
                # all DOFs are free: no FreeDofs mask (it makes NGSolve copy the matrix). A fresh
                # factorisation each step: PARDISO's Update() path is not bitwise reproducible on restart.
                inv = self._inv = self.a.mat.Inverse(inverse=self.inverse)
            except Exception as exc:  # noqa: BLE001 - the solver's own message is kept
                self._inv = None
                raise SolveError(f"factorisation failed: {exc}") from exc
            t2 = time.perf_counter()
            self.state.vec.data = inv * self.f.vec
            t3 = time.perf_counter()
        import numpy as np

        if not np.all(np.isfinite(self.state.vec.FV().NumPy())):
            raise SolveError("linear solve returned non-finite values")
        self.dissipation = self.dissipation_rate()  # D^{n+1} on Γ_h^n
        if self.has_beta and not self.model.freeze_beta:
            self.dissipation += self.molecular.rate_dissipation()
            self.molecular.accept()
        s.move(self.d.vec)
        if self.gauss is not None:
            self.gauss.update()  # K_h^{n+1}: for the diagnostics and the next β-step
        self.Vn.vec.data = self.V.vec
        self.dn.vec.data = self.d.vec
        self.Hn.vec.data = self.H.vec
        self.pn.vec.data = self.p.vec
        self.tau_prev.Set(self.dt)
        self.step_count += 1
        t4 = time.perf_counter()
        return StepTimings(assembly=t1 - t0, factorization=t2 - t1, solve=t3 - t2,
                           total=t4 - t0 + extras.get("t_beta", 0.0), extras=extras)

    # ------------------------------------------------------------------ state I/O
    def state_arrays(self) -> dict:
        """Everything a restart needs, as numpy copies of DOF vectors (lifted fields, geometry)."""
        import numpy as np

        out = {name: np.array(gf.vec.FV().NumPy()) for name, gf in self._state_fields().items()}
        out["scalars"] = np.array([self.A0, self.tau.Get(), self.tau_prev.Get(), float(self.step_count),
                                   float(getattr(self, "dissipation", 0.0))])
        return out

    def load_state(self, arrays: dict) -> None:
        """Inverse of ``state_arrays`` (bitwise): geometry, V^n, d^n, H^n, p̃^n, β^n, then K_h."""
        fields = self._state_fields()
        self.mesh.UnsetDeformation()
        for name, gf in fields.items():
            vec = arrays[name]
            if vec.shape != gf.vec.FV().NumPy().shape:
                raise ValueError(f"checkpoint field '{name}' has {vec.size} DOFs, this mesh {len(gf.vec)}")
            gf.vec.FV().NumPy()[:] = vec
        self.mesh.SetDeformation(self.surface.displacement)
        A0, tau, tau_prev, steps, diss = arrays["scalars"]
        self.A0 = float(A0)
        self.tau.Set(float(tau))
        self.tau_prev.Set(float(tau_prev))
        self.step_count = int(steps)
        self.dissipation = float(diss)
        if self.gauss is not None:
            self.gauss.update()

    def _state_fields(self) -> dict:
        f = {"displacement": self.surface.displacement, "V": self.Vn, "d": self.dn, "H": self.Hn, "p": self.pn}
        if self.has_beta:
            f["beta"] = self.beta
        return f

    def dissipation_rate(self) -> float:
        """D = Σ_dissipative (σ(V), G(V)) + (η(V), n(V)) (paper, section energy_rate), V = V^{n+1} on Γ_h^n."""
        f = self.fields(self.V, self.H)
        total = ngs.CF(0.0)
        for stress in self.model.stresses():
            if not stress.dissipative:
                continue
            sig, eta = stress.implicit(f)
            if sig is not None:
                total += ngs.InnerProduct(sig, G(self.V))
            if eta is not None:
                total += ngs.InnerProduct(eta, n_of(self.V, f.nu))
        return float(self.surface.integrate(total, order=8))


def redistribute_mesh(surface: Surface, Xs, Ss, inverse: str = "pardiso", move: bool = True):
    """One BGN pass with V = 0: (H ν, Y) + (G(d), G(Y)) = −(Div_C Y, 1), (d·ν, ψ) = 0; then X += d.

    Returns H: the curvature the time steps' (F3) assigns to the current surface. NUMERICS.md §5.
    """
    fes = ngs.FESpace([Ss, Xs])
    (H, d), (psi, Y) = fes.TnT()
    nu, dS = surface.normal, surface.ds(QUAD_ORDER)
    a = ngs.BilinearForm(fes)
    a += (H * ngs.InnerProduct(nu, Y) + ngs.InnerProduct(G(d), G(Y))).Compile() * dS
    a += (ngs.InnerProduct(d, nu) * psi).Compile() * dS
    f = ngs.LinearForm(fes)
    f += (-div_C(Y)).Compile() * dS
    sol = ngs.GridFunction(fes)
    with ngs.TaskManager():
        a.Assemble()
        f.Assemble()
        sol.vec.data = a.mat.Inverse(fes.FreeDofs(), inverse=inverse) * f.vec
    if move:
        surface.move(sol.components[1].vec)
    H = ngs.GridFunction(Ss, "H")
    H.vec.data = sol.components[0].vec
    return H


def weak_mean_curvature(surface: Surface, Ss: ngs.FESpace, inverse: str = "pardiso") -> ngs.GridFunction:
    """H^0: L²-projection of κ·ν where (κ, Y) = −(∇_C X, ∇_C Y) = −(Div_C Y, 1) (NUMERICS.md §5)."""
    mesh = surface.mesh
    Xs = ngs.VectorH1(mesh, order=2)
    dS = surface.ds(QUAD_ORDER)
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
