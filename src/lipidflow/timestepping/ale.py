"""The one stepper (docs/numerics.md §7, §15): a step n → n+1 of any registered scheme with any mesh motion.

1. Γ̃: move the mesh to the extrapolated surface X̃ = Σ e_i X^{n−i} (Euler: Γ̃ = Γ_h^n); N, K_h(Γ̃);
2. the extra fields' sub-step on Γ̃ (β first: Lie splitting for Euler, (B0) for BDF2);
3. the fluid + mesh system on Γ̃ with φ^{n+1} (one linear solve), D^{n+1} on Γ̃;
4. move to X^{n+1} = X̃ + e (volume projection), d^{n+1}, V_o^{n+1} = ∂_τX^{n+1}, w^{n+1} = V^{n+1} − V_o^{n+1}; the
   histories shift and the clock advances.

The scheme (:mod:`~lipidflow.timestepping.schemes`) gives the coefficients, the mesh motion
(:mod:`~lipidflow.timestepping.motion`) the mesh rows; nothing here depends on either by name.
"""
from __future__ import annotations

import time

import ngsolve as ngs

from ..discretization.curvature import DistributionalGaussCurvature
from ..discretization.redistribution import redistribute_mesh
from ..discretization.spaces import BND, pressure_p1, scalar_p2, vector_p2
from ..discretization.state import State
from ..geometry.surfaces import Surface
from ..models.base import Model
from . import restart
from .clock import Clock, StepTimings
from .constraints import VolumeConstraint
from .fields import ScalarFieldStep
from .fluid import FluidSystem
from .history import History
from .linsolve import SolveError, SolveStats, make_linear_solver   # noqa: F401 (SolveError: re-exported)
from .motion import MeshMotion, get_motion
from .schemes import Scheme, get_scheme

__all__ = ["ALEStepper", "Clock", "StepTimings", "SolveError"]


class ALEStepper:
    """Advances a :class:`~lipidflow.discretization.state.State` of ``model`` on ``surface`` by one step of
    ``scheme`` (``"euler"``, ``"bdf2"``, … :func:`~lipidflow.timestepping.schemes.scheme_names`) with the mesh
    motion ``motion`` (``"bgn"``, ``"area"``).

    Owns the clock (step, t, τ, τ_{n−1}), the histories the scheme needs, the area feedback, the sub-steps of the
    model's extra fields and the fluid system. ``initialize`` sets the initial state (docs/numerics.md §5),
    ``step`` advances it, ``state_arrays``/``load_state`` are the restart format (bitwise).

    ``area_relaxation`` T_A of the area feedback (0: A₀ restored in every step; docs/numerics.md §13);
    ``initial_passes`` BGN passes with V = 0 redistribute the initial nodes before t = 0; ``reparametrize_dt``: one
    such pass with the fields carried along (:meth:`reparametrize`) at each multiple of it (None: never);
    ``tangential_relaxation``: T_r of the area motion's relaxation to BGN's nodes (None: its default, 0: off).
    """

    def __init__(self, model: Model, surface: Surface, dt: float, area_correction: bool = True,
                 inverse: str = "pardiso", field_iterations: int = 1, solver="reuse",
                 volume: VolumeConstraint | None = None, *, scheme: str | Scheme = "euler",
                 motion: str | MeshMotion = "bgn", area_relaxation: float = 0.0, initial_passes: int = 3,
                 reparametrize_dt: float | None = None, tangential_relaxation: float | None = None):
        self.model, self.surface = model, surface
        self.scheme = get_scheme(scheme) if isinstance(scheme, str) else scheme
        self.motion = get_motion(motion) if isinstance(motion, str) else motion
        if tangential_relaxation is not None and hasattr(self.motion, "tangential_relaxation"):   # 0: off
            self.motion.tangential_relaxation = float(tangential_relaxation) or None
        self.order = self.scheme.order
        self.volume = volume          # None: the enclosed volume is free (the paper's setting)
        mesh = surface.mesh
        self.inverse = inverse
        self.linear_solver = make_linear_solver(solver, inverse) if isinstance(solver, str) else solver
        self.area_correction, self.area_relaxation = area_correction, float(area_relaxation)
        self.initial_passes = int(initial_passes)
        self.reparametrize_dt = reparametrize_dt   # one BGN pass with field transfer at each multiple of it
        self.area_integral = self._area_integral_next = 0.0   # I of the area feedback's PI loop (T_A > 0)
        self.tau = ngs.Parameter(dt)
        self.tau_prev = ngs.Parameter(dt)  # τ of the previous step
        self.clock = Clock(self.tau)
        self.area_rate = ngs.Parameter(0.0)
        self.volume_rate = ngs.Parameter(0.0) if volume is not None else None
        self.Xs, self.Qs, self.Ss = vector_p2(mesh), pressure_p1(mesh), scalar_p2(mesh)
        k = self.scheme.steps
        self.coef = {f"a{i}": ngs.Parameter(0.0) for i in range(k + 1)}
        self.coef.update({f"e{i}": ngs.Parameter(0.0) for i in range(k)})
        self.alphas: tuple[float, ...] = ()      # of the last step (the energy residual uses them)
        self.N = ngs.GridFunction(self.Xs, "N") if (self.motion.needs_normal_field or volume) else None
        self.mesh_rhs = ngs.GridFunction(self.Xs, "mesh_rhs")   # c of ∂_τX^{n+1} = (α₀e + c)/τ
        self._shape_shift = ngs.GridFunction(self.Xs, "shape_shift")
        self.specs = model.fields()
        fields = {}
        for spec in self.specs:
            fields[spec.name] = gf = ngs.GridFunction(self.Ss, spec.name)
            gf.Set(spec.initial, definedon=mesh.Boundaries(BND))
        self.gauss = None
        if any(spec.gauss_curvature for spec in self.specs):
            self.gauss = DistributionalGaussCurvature(surface, self.Ss)   # K_h (Gauss–Bonnet consistent)
        self.state = State(surface, V=ngs.GridFunction(self.Xs, "V"), p=ngs.GridFunction(self.Qs, "p"),
                           H=ngs.GridFunction(self.Ss, "H"), d=ngs.GridFunction(self.Xs, "d"), fields=fields,
                           K=self.gauss.K if self.gauss is not None else None, A0=surface.area())
        self.w = ngs.GridFunction(self.Xs, "w")   # w^n = V^n − V_o^n, the mesh-relative velocity
        st = self.state
        # u^n during a step: the state's own functions, except the fields (solved in place first): copies
        self.current = {"V": st.V, "H": st.H, "w": self.w, "d": st.d,
                        **{name: ngs.GridFunction(self.Ss, f"{name}_n") for name in fields}}
        self.history = History(self.current, k - 1)
        self.substeps = [ScalarFieldStep(spec, self, field_iterations) for spec in self.specs if not spec.frozen]
        self.system = FluidSystem(self)
        self.fes = self.system.fes
        self.estimator = None     # LocalErrorEstimator when the step size is error-controlled
        self.local_error: float | None = None

    # ------------------------------------------------------------------ the scheme's expressions
    def levels(self, name: str) -> list:
        """[u^n, u^{n−1}, …] (GridFunctions) of a quantity, as many as the scheme has."""
        return [self.current[name], *self.history.levels[name]]

    def _combination(self, name: str, first: int):
        """Σ_i c_{first+i} u^{n−i} with the coefficient Parameters "e…" (first = 0) or "a…" (first = 1)."""
        prefix = "e" if first == 0 else "a"
        out = None
        for i, u in enumerate(self.levels(name)):
            term = self.coef[f"{prefix}{first + i}"] * u
            out = term if out is None else out + term
        return out

    def extrapolated(self, name: str):
        """ũ = Σ e_i u^{n−i} (a CoefficientFunction of the step's coefficients)."""
        return self._combination(name, 0)

    def known(self, name: str):
        """Σ_{i≥1} α_i u^{n+1−i}: the known part of τ∂_τu^{n+1}."""
        return self._combination(name, 1)

    def _known_scalar(self, current: float, older: list[float]) -> float:
        """Σ_{i≥1} α_i q^{n+1−i} of a scalar (area, volume) with its history."""
        a = self.alphas
        return a[1] * current + sum(ai * qi for ai, qi in zip(a[2:], older))

    def extrapolation_vector(self, name: str):
        lv, e = self.levels(name), self._e
        out = lv[0].vec.CreateVector()
        out.data = e[0] * lv[0].vec
        for i in range(1, len(e)):
            out.data += e[i] * lv[i].vec
        return out

    # ------------------------------------------------------------------ clock and step size
    def enable_error_estimate(self) -> None:
        """Estimate the local error of every step (``local_error``; docs/numerics.md §15.3)."""
        from .error import LocalErrorEstimator

        self.estimator = LocalErrorEstimator(self, nodal_fields=self.motion.smooth_nodes)

    def set_dt(self, dt: float) -> None:
        self.tau.Set(dt)

    @property
    def dt(self) -> float:
        return self.tau.Get()

    @property
    def dt_previous(self) -> float:   # τ of the last step taken
        return self.tau_prev.Get()

    @property
    def t(self) -> float:
        return self.clock.t

    @property
    def step_count(self) -> int:
        return self.clock.step

    # ------------------------------------------------------------------ initial state
    def initialize(self, velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0),
                   redistribute: int | None = None, **initial_fields) -> None:
        """V^0 = a + ω × X, d^0 = 0, w^0 = V^0, H^0 = the motion's curvature of Γ_h^0, extra fields φ⁰ (numerics §5).

        ``redistribute`` (default: the stepper's ``initial_passes``) BGN passes (F3)+(F4) with V = 0 first move the
        nodes tangentially toward the distribution BGN maintains. H^0 is then the curvature the motion's own
        curvature equation assigns to Γ_h^0 (``motion.initial_curvature``): another discrete curvature differs from
        it by O(h²) (U_H 20.49 vs 20.65 at maxh 0.3), which would appear as a spurious energy jump in step 1.
        ``initial_fields`` give initial values of extra fields by name (a number or a CoefficientFunction;
        default: the field's declared initial value).
        """
        st, mesh = self.state, self.surface.mesh
        for _ in range(self.initial_passes if redistribute is None else redistribute):
            redistribute_mesh(self.surface, self.Xs, self.Ss, self.inverse)
        H0 = self.motion.initial_curvature(self.surface, self.Xs, self.Ss, self.inverse)
        X = self.surface.position
        V0 = ngs.CF(tuple(float(v) for v in velocity)) + ngs.Cross(ngs.CF(tuple(map(float, angular_velocity))), X)
        st.V.Set(V0, definedon=mesh.Boundaries(BND))
        st.d.vec[:] = 0.0
        self.w.vec.data = st.V.vec
        st.H.vec.data = H0.vec
        unknown = set(initial_fields) - set(st.fields)
        if unknown:
            raise ValueError(f"initial values for unknown field(s) {sorted(unknown)} of model {self.model.name}")
        for spec in self.specs:
            st.fields[spec.name].Set(initial_fields.get(spec.name, spec.initial), definedon=mesh.Boundaries(BND))
        if self.gauss is not None:
            self.gauss.update()
        st.A0 = self.surface.area()
        self.clock.step, self.clock.t = 0, 0.0
        st.volume_target = self.surface.volume()
        if self.volume is not None:
            self.volume.start(st.volume_target, st.A0)
            st.volume_target = self.volume.target(0.0)
        st.pressure_jump = st.pressure_power = 0.0
        self.area_integral = self._area_integral_next = 0.0
        self.history.reset(self.surface)
        if self.estimator is not None:
            self.estimator.reset()

    # ------------------------------------------------------------------ one step
    def step(self) -> StepTimings:
        """Advance one step (``local_error`` is then its estimated local error, or None without an estimator)."""
        t0, tau = self.clock.t, self.dt
        if self.estimator is not None:
            self.estimator.begin()
        tim = self._advance()
        if self.estimator is not None:
            self.local_error = self.estimator.finish(tau)
        T = self.reparametrize_dt   # a pass at the first step at or past each multiple of T (stateless: restart-safe)
        if T and int(self.clock.t / T + 1e-9) > int(t0 / T + 1e-9):
            self.reparametrize(1)
        return tim

    def _set_coefficients(self) -> None:
        taus = [self.dt, *self.history.taus[: self.history.filled]]   # the start-up uses fewer levels
        self.alphas = a = self.scheme.alphas(taus)
        self._e = e = self.scheme.extrapolation(taus)
        for i in range(self.scheme.steps + 1):
            self.coef[f"a{i}"].Set(a[i] if i < len(a) else 0.0)
        for i in range(self.scheme.steps):
            self.coef[f"e{i}"].Set(e[i] if i < len(e) else 0.0)

    def _mesh_shifts(self):
        """(s, c): X̃ − X^n = −Σ_{i≥1} e_i (X^n − X^{n−i}) and c = α₀s − Σ_{j≥2} α_j (X^n − X^{n+1−j})."""
        d_levels = self.levels("d")
        back = []                         # X^n − X^{n−i}, i = 1, 2, …
        acc = None
        for dv in d_levels:
            acc = dv.vec.CreateVector() if acc is None else acc
            if not back:
                acc.data = dv.vec
            else:
                acc.data += dv.vec
            b = acc.CreateVector()
            b.data = acc
            back.append(b)
        s = d_levels[0].vec.CreateVector()
        s[:] = 0.0
        for i in range(1, len(self._e)):
            s.data -= self._e[i] * back[i - 1]
        if len(self._e) > 1 and not self.motion.smooth_nodes:
            # extrapolate the shape, not the parametrisation: a motion whose tangential node motion jumps per
            # step (BGN) would have the jump repeated by the extrapolation and undone by the next solve — an
            # oscillation that inverted elements within 30 BDF2 steps on the paper experiment (maxh 0.3)
            tmp = self._shape_shift
            tmp.vec.data = s
            tmp.Set(ngs.InnerProduct(tmp, self.surface.normal) * self.surface.normal,
                    definedon=self.surface.mesh.Boundaries(BND))
            s.data = tmp.vec
        c = self.mesh_rhs.vec
        c.data = self.alphas[0] * s
        for j in range(2, len(self.alphas)):
            c.data -= self.alphas[j] * back[j - 2]
        return s

    def _area_rate(self, An: float, area_tilde: float) -> float:
        """r_A of (F2), the relative area rate ∫Div_C V/A asked of the step (docs/numerics.md §13). T_A = 0: asks
        for A^{n+1} = A₀ (a drift δ becomes δ/τ in Div_C V). T_A > 0: a PI loop on ε = A/A₀ − 1, r_A = −2ε/T − I at
        t^{n+1}, İ = ε/T², T = max(T_A, 2τ), critically damped in time T (I learns the space discretisation's
        area source, so ε → 0 without a 1/τ term)."""
        st, a, tau = self.state, self.alphas, self.dt
        if self.area_relaxation <= 0:   # less the motion's own area rate (its tangential relaxation's)
            rate = (a[0] * st.A0 + self._known_scalar(An, self.history.areas)) / tau - self.motion.area_source
            return rate / area_tilde
        T = max(self.area_relaxation, 2 * tau)
        # ε at t^{n+1} by the scheme's extrapolation, I by the trapezoidal rule: the loop is as accurate in time as
        # the scheme (ε^n and a rectangle rule lagged r_A by a step: EOC 1.61 instead of 1.84 without the feedback)
        eps = [A / st.A0 - 1.0 for A in (An, *self.history.areas)]
        eps_next = sum(e * x for e, x in zip(self._e, eps))
        self._area_integral_next = self.area_integral + 0.5 * tau * (eps[0] + eps_next) / T**2
        return -2 * eps_next / T - self._area_integral_next

    def _advance(self) -> StepTimings:
        t_start = time.perf_counter()
        s, st, sysm = self.surface, self.state, self.system
        self._set_coefficients()
        a, tau = self.alphas, self.dt
        for name in st.fields:
            self.current[name].vec.data = st.fields[name].vec
        An = s.area()
        vol_n = s.volume() if self.volume is not None else 0.0
        shift = self._mesh_shifts()
        moved = len(self._e) > 1
        if moved:
            s.move(shift)                                 # Γ̃
        if self.N is not None:
            self.N.Set(s.normal, definedon=s.mesh.Boundaries(BND))
        self.motion.prepare(self)                         # the mesh rows' explicit data on Γ̃
        if self.area_correction:
            self.area_rate.Set(self._area_rate(An, s.area() if moved else An))
        if self.volume is not None:
            target = self.volume.target(self.clock.t + tau)
            self.volume_rate.Set((a[0] * target + self._known_scalar(vol_n, self.history.volumes)) / tau)
            self.system.volume_compliance = self.volume.compliance(st.A0, self.model)
        if self.gauss is not None and moved:
            self.gauss.update()                           # K_h(Γ̃)
        t_sub = time.perf_counter()
        diss = 0.0
        try:
            for sub in self.substeps:                     # φ^{n+1} on Γ̃ first
                sub.solve()
                diss += sub.rate_dissipation()
            t_sub = time.perf_counter() - t_sub
            t1, stats = self._solve_system()
        except SolveError:
            if moved:
                shift.data *= -1.0
                s.move(shift)                             # back to Γ^n: the state is unchanged up to φ
            raise
        st.dissipation = sysm.dissipation_rate() + diss   # D^{n+1} on Γ̃
        e = sysm.d.vec
        s.move(e)                                         # X^{n+1} = X̃ + e
        if self.volume is not None:
            e.data += self._project_volume(target)
            st.pressure_jump = sysm.pressure_jump
            st.pressure_power = st.pressure_jump * (target - vol_n) / tau
        if self.gauss is not None:
            self.gauss.update()                           # K_h^{n+1}
        self.history.push(An, vol_n, tau)                      # u^n → u^{n−1}, …
        self.area_integral = self._area_integral_next
        d_new = e.CreateVector()
        d_new.data = e + shift                            # d^{n+1} = X^{n+1} − X^n
        st.V.vec.data = sysm.V.vec
        st.H.vec.data = sysm.H.vec
        st.p.vec.data = sysm.p.vec
        # w^{n+1} = V^{n+1} − V_o^{n+1}, V_o^{n+1} = (α₀e + c)/τ (Euler: d^{n+1}/τ)
        self.w.vec.data = st.V.vec - (a[0] / tau) * e - (1.0 / tau) * self.mesh_rhs.vec
        st.d.vec.data = d_new
        self.tau_prev.Set(tau)
        self.clock.t += tau
        self.clock.step += 1
        if self.volume is not None:
            st.volume_target = self.volume.target(self.clock.t)
        t4 = time.perf_counter()
        return StepTimings.with_solve(stats, substeps=t_sub, assembly=t1 - t_start - t_sub, total=t4 - t_start)

    def _project_volume(self, target: float) -> ngs.BaseVector:
        """Move Γ^{n+1} by δN (N the P2 interpolant of ν, δ = (V* − V)/∫N·ν) so that its volume is V* up to
        O(δ²), and return the shift (added to d^{n+1}). δ is the step's O(τ²) volume defect plus τεΔp (§17.3):
        ~1e-6 of R, far below the discretisation error, while (F4) alone leaves a relative drift ~1e-5."""
        s, N = self.surface, self.N
        N.Set(s.normal, definedon=s.mesh.Boundaries(BND))
        delta = (target - s.volume()) / float(s.integrate(ngs.InnerProduct(N, s.normal)))
        shift = N.vec.CreateVector()
        shift.data = delta * N.vec
        s.move(shift)
        return shift

    def _solve_system(self) -> tuple[float, SolveStats]:
        """Assemble and solve the fluid system on the current mesh; SolveError on failure.
        Returns the time after assembly and the solve's statistics."""
        sysm = self.system
        with ngs.TaskManager():
            sysm.a.Assemble()
            sysm.f.Assemble()
            sysm.finish_assembly()
            t1 = time.perf_counter()
            # LinearSolveError (a SolveError) on a failed factorisation, a non-finite or too large residual
            stats = self.linear_solver.solve(sysm.a.mat, sysm.f.vec, sysm.solution.vec)
        return t1, stats

    def reparametrize(self, passes: int = 1) -> None:
        """Move the nodes of Γ^n tangentially by ``passes`` BGN passes with V = 0 (the shape is kept up to the P2
        interpolation) and carry every field and every history level (d and the older levels too: the history of
        the point now at the node, and the error estimate's levels) to the new nodes, q ← q + ∇q·r
        (docs/numerics.md §15.1): the scheme and its estimate go on with their full histories."""
        from .history import carry_to_new_nodes

        st = self.state
        carry = {"V": st.V, "H": st.H, "w": self.w, "d": st.d, **st.fields}
        carry.update({f"{name}_{i}": gf for name, lv in self.history.levels.items() for i, gf in enumerate(lv)})
        if self.estimator is not None:
            carry.update(self.estimator.levels_to_carry())
        carry_to_new_nodes(self.surface, self.Xs, self.Ss, self.inverse, carry, passes)
        if self.estimator is not None:
            self.estimator.carried()
        if self.gauss is not None:
            self.gauss.update()

    def solver_arrays(self) -> dict:
        """The linear solvers' restart state (checkpoints only: a retried step keeps the solvers as they are)."""
        return restart.solver_arrays(self)

    # ------------------------------------------------------------------ restart
    def state_arrays(self) -> dict:
        """Everything a restart needs (:func:`~lipidflow.timestepping.restart.stepper_arrays`)."""
        return restart.stepper_arrays(self)

    def load_state(self, arrays: dict) -> None:
        """Inverse of ``state_arrays``, bitwise (:func:`~lipidflow.timestepping.restart.load_stepper`)."""
        restart.load_stepper(self, arrays)
