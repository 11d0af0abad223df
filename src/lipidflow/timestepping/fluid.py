"""The fluid + mesh system of one step (docs/numerics.md §3, §15.2), monolithic, on the surface Γ̃ the stepper
assembles on (Γ_h^n for Euler, the extrapolated surface for BDF2), for every scheme and mesh motion."""
from __future__ import annotations

import ngsolve as ngs

from ..discretization import quadrature
from ..discretization.spaces import BND
from ..discretization.state import State
from ..discretization.surface_ops import G, div_C, n_of
from ..models.base import Fields, Model

__all__ = ["FluidSystem", "model_fields"]


def model_fields(model: Model, state: State, V, H, fields: dict | None = None) -> Fields:
    """The stress arguments on the current surface: (V, H) (trial functions or GridFunctions), the explicit
    geometry, β (2/3 for a model without it), K_h and the extra fields (``fields`` replaces the state's, e.g. by
    their extrapolations)."""
    return Fields.on(state.surface, V, H, state.fields if fields is None else fields, state.K)


class FluidSystem:
    r"""The linear system of a step (docs/numerics.md §3 (F1)–(F2), §15.2 (B1)–(B2)) for a model given as (σ, η)
    pairs, with the mesh rows of the stepper's :class:`~lipidflow.timestepping.motion.MeshMotion`.

    Unknowns (V, p̃, H, e, mesh extras, multipliers) ∈ [P2]³ × P1 × P2 × [P2]³ × … on Γ̃, X^{n+1} = X̃ + e, with the
    scheme's difference quotient ∂_τ (α₀, α₁, … of :mod:`~lipidflow.timestepping.schemes`) and extrapolation w̃:

    * (F1) ρ(∂_τV^{n+1}, W) + ρ(G(V)w̃, W) + (p̃, Div_C W) + Σ_k [(σ_k, G(W)) + (η_k, n(W))] = 0, w = V − V_o the
      mesh-relative velocity (Euler: w̃ = w^n = V^n − d^n/τ_{n−1}, §3.2);
    * (F2) (Div_C V, q) = (r_A, q), r_A the area feedback of the stepper (§13);
    * the mesh rows of the motion (BGN: (F3)–(F4));
    * with ``volume_rate`` (the enclosed-volume constraint, §17): the pressure jump Δp ∈ ℝ adds −Δp(W·ν, 1) to (F1)
      and the row −(V·ν, μ) − εΔp μ = −(Q/Aⁿ, μ), i.e. ∫V·ν = Q − εΔp: Q the feedback rate of the volume target,
      ε a tiny compliance (a membrane permeability) that keeps the system regular at v = 1 (§17.2).

    For ρ = 0 the rigid motions form a kernel (§6): Lagrange multipliers enforce ∫V = 0 and, where no
    immobility damps rotations, ∫X × V = 0.
    """

    #: keyword arguments of every integrand's ``Compile`` (benchmarks/assembly_profile.py measures realcompile)
    compile_flags: dict = {}

    def __init__(self, step):
        self.step = step
        self.model, self.state = model, state = step.model, step.state
        mesh = state.surface.mesh
        self.tau, self.area_rate, self.volume_rate = step.tau, step.area_rate, step.volume_rate
        Xs, Qs, Ss = step.Xs, step.Qs, step.Ss
        rho = model.rho
        self.n_trans = 3 if rho == 0 else 0
        self.n_rot = 3 if (rho == 0 and model.rigid_rotations_free()) else 0
        bnd = mesh.Boundaries(BND)
        self.n_vol = 0 if self.volume_rate is None else 1
        self.volume_compliance = 0.0   # ε of the regularised row (§17.2), set by the stepper
        extra = [ngs.NumberSpace(mesh, definedon=bnd) for _ in range(self.n_trans + self.n_rot + self.n_vol)]
        self.mesh_extra = step.motion.extra_spaces(mesh, Ss)
        self.fes = ngs.FESpace([Xs, Qs, Ss, Xs, *self.mesh_extra, *extra])
        self.solution = ngs.GridFunction(self.fes)
        self._build_forms()

    @property
    def V(self):
        return self.solution.components[0]

    @property
    def p(self):
        return self.solution.components[1]

    @property
    def H(self):
        return self.solution.components[2]

    @property
    def d(self):
        """The mesh unknown e (X^{n+1} = X̃ + e; Euler: e = d^{n+1})."""
        return self.solution.components[3]

    @property
    def pressure_jump(self) -> float:
        """Δp = p_in − p_out of the last solve (0 without the volume constraint)."""
        return float(self.solution.components[-1].vec[0]) if self.n_vol else 0.0

    def stress_fields(self, V, H) -> Fields:
        return model_fields(self.model, self.state, V, H)

    def inertia_terms(self, V, W):
        """ρ/τ(α₀V + α₁V^n + …, W) + ρ(G(V)w̃, W): (lhs, rhs) lists."""
        step, rho = self.step, self.model.rho
        c, tau = step.coef, self.tau
        return ([rho * c["a0"] / tau * ngs.InnerProduct(V, W), rho * ngs.InnerProduct(G(V) * step.extrapolated("w"), W)],
                [-rho / tau * ngs.InnerProduct(step.known("V"), W)])

    def _build_forms(self):
        m, st = self.model, self.state
        s = st.surface
        trials, tests = self.fes.TrialFunction(), self.fes.TestFunction()
        V, p, H, d = trials[:4]
        W, q, psi, Y = tests[:4]
        f = self.stress_fields(V, H)
        nu = f.nu
        dS = s.ds(quadrature.SYSTEM)
        GW, nW = G(W), n_of(W, nu)
        # one integrator per term: NGSolve assembles small compiled integrands ~3x faster than one big sum
        k = len(self.mesh_extra)
        lhs_m, rhs_m = self.step.motion.terms(self.step, V, H, d, psi, Y, nu, trials[4:4 + k], tests[4:4 + k])
        lhs, names = [p * div_C(W) + div_C(V) * q], ["pressure, inextensibility (F1), (F2)"]
        rhs, rhs_names = [rhs_m + self.area_rate * q], ["mesh, area feedback (F3), (F2)"]
        if m.rho:
            lhs_i, rhs_i = self.inertia_terms(V, W)
            lhs += lhs_i
            names += ["inertia: rho/tau mass", "inertia: rho G(V) w"][:len(lhs_i)]
            rhs += rhs_i
            rhs_names += ["inertia"] * len(rhs_i)
        for stress in m.stresses():
            for (sig, eta), out, out_names, sign in ((stress.implicit(f), lhs, names, 1.0),
                                                     (stress.explicit(f), rhs, rhs_names, -1.0)):
                term = None
                if sig is not None:
                    term = ngs.InnerProduct(sig, GW)
                if eta is not None:
                    term = ngs.InnerProduct(eta, nW) if term is None else term + ngs.InnerProduct(eta, nW)
                if term is not None:
                    out.append(sign * term)
                    out_names.append(f"{type(stress).__name__} ({stress.label or 'stress'})")
        lhs += lhs_m
        names += ["mesh (F3)", "mesh (F4)"][:len(lhs_m)] + ["mesh"] * max(0, len(lhs_m) - 2)
        # rigid-motion multipliers (Stokes limit)
        mult_tr, mult_te = trials[4 + k:], tests[4 + k:]
        X = s.position
        for i in range(self.n_trans):
            lhs.append(mult_tr[i] * W[i] + mult_te[i] * V[i])
            names.append(f"translation multiplier {i}")
        if self.n_rot:
            XV, XW = ngs.Cross(X, V), ngs.Cross(X, W)
            for i in range(self.n_rot):
                lam, mu = mult_tr[self.n_trans + i], mult_te[self.n_trans + i]
                lhs.append(lam * XW[i] + mu * XV[i])
                names.append(f"rotation multiplier {i}")
        if self.n_vol:   # enclosed volume: −Δp(W·ν, 1) − (V·ν, μ) − εΔp μ = −Q μ
            dp, mu = mult_tr[-1], mult_te[-1]
            # the (Δp, μ) entry and the row's right-hand side are set in finish_assembly: a sum over all elements
            # in threads would not be bitwise reproducible; this term only reserves the entry
            lhs.append(-(dp * ngs.InnerProduct(W, nu) + mu * ngs.InnerProduct(V, nu)) - 1.0 * dp * mu)
            names.append("volume multiplier (pressure jump)")
        self.term_names, self.rhs_term_names = names, rhs_names   # one per integrator of a and f
        self.a = ngs.BilinearForm(self.fes)
        for term in lhs:
            self.a += term.Compile(**self.compile_flags) * dS
        self.f = ngs.LinearForm(self.fes)
        for term in rhs:
            self.f += term.Compile(**self.compile_flags) * dS

    def finish_assembly(self) -> None:
        """Entries set directly after ``a.Assemble()``, ``f.Assemble()``: the volume row's −ε and −Q (§17)."""
        if self.n_vol:
            i = self.fes.Range(len(self.fes.components) - 1).start
            self.a.mat[i, i] = -self.volume_compliance
            self.f.vec[i] = -self.volume_rate.Get()

    def dissipation_rate(self) -> float:
        """D^{n+1} = Σ_dissipative (σ(V), G(V)) + (η(V), n(V)) (paper, section energy_rate) of the solution V^{n+1},
        H^{n+1} on the surface the system was assembled on (Γ̃; Γ_h^n for Euler): the rate that testing (F1) with
        W = V^{n+1} produces, so that the discrete energy law of docs/numerics.md §8 holds with it."""
        V = self.V
        f = self.stress_fields(V, self.H)
        total = ngs.CF(0.0)
        for stress in self.model.stresses():
            if not stress.dissipative:
                continue
            sig, eta = stress.implicit(f)
            if sig is not None:
                total += ngs.InnerProduct(sig, G(V))
            if eta is not None:
                total += ngs.InnerProduct(eta, n_of(V, f.nu))
        return float(self.state.surface.integrate(total, order=quadrature.DIAGNOSTIC))
