"""The config schema: the TOML tables as frozen pydantic models (unknown keys rejected) and :class:`RunConfig`,
the whole file; ``[model]`` and ``[initial]`` are derived from the registered model (:mod:`.model_tables`)."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, SerializeAsAny, field_validator, model_validator

from .._schema import HarmonicTerm, _Strict
from ..geometry.surfaces import min_radial_extent, spheroid_axes
from ..loop.adaptive import CONTROLLERS
from ..timestepping.motion import motion_names
from ..timestepping.schemes import scheme_names
from .errors import ConfigError
from .model_tables import (InitialSection, ModelSection, check_initial_values, initial_config_class,
                           model_config_class)

__all__ = ["ConfigError", "RunConfig", "SurfaceConfig", "TimeConfig", "MeshConfig", "OutputConfig", "SolverConfig",
           "ConstraintsConfig", "RemeshConfig", "ContactConfig", "MetaConfig"]


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


#: one term A_lm Y_lm of r = R + Σ A_lm Y_lm (real orthonormal harmonics)
PerturbationConfig = HarmonicTerm


class SurfaceConfig(_Strict):
    """``[surface]``: the initial surface Γ_0. An ellipsoid is given by ``axes`` or by ``reduced_volume`` v and
    ``kind`` (a prolate or oblate spheroid of reduced volume v whose area is that of the sphere of ``radius``)."""

    shape: Literal["sphere", "ellipsoid", "file"] = "sphere"
    """The initial surface: a sphere of ``radius``, an ellipsoid (``axes``, or ``reduced_volume`` with ``kind``) or a triangulated surface file (``path``)."""
    radius: Positive = 1.0
    """Sphere radius R; for an ellipsoid given by ``reduced_volume``, the radius of the sphere of equal area."""
    axes: Annotated[list[Positive], Field(min_length=3, max_length=3)] | None = None
    """Ellipsoid semi-axes [a, b, c] along x, y, z (not with ``reduced_volume``)."""
    reduced_volume: Annotated[float, Field(gt=0, lt=1)] | None = None
    """Ellipsoid: the reduced volume v = V/((4π/3)R_A³) of a prolate or oblate spheroid (with ``kind``)."""
    kind: Literal["prolate", "oblate"] | None = None
    """Ellipsoid with ``reduced_volume``: a prolate (cigar) or oblate (disc) spheroid about the z axis."""
    path: str | None = None
    """``shape = "file"``: a closed triangulated surface read with meshio (STL, OBJ, PLY, VTU, Gmsh, OFF); relative to the config file."""
    maxh: Annotated[float, Field(gt=0, le=10)] = 0.15
    """Target mesh size h of the surface mesh (netgen); DOFs ≈ 33·4π(R/maxh)² (``lipidflow check`` compares the estimated memory with the machine's)."""
    perturbation: list[PerturbationConfig] = []
    """Radial perturbation r = R + Σ A_lm Y_lm(x̂) with real orthonormal spherical harmonics: a list of tables ``{l, m, amplitude}`` (sphere and ellipsoid)."""

    @model_validator(mode="after")
    def _shape_keys(self):
        if self.shape == "ellipsoid":
            if (self.axes is None) == (self.reduced_volume is None):
                raise ValueError("shape = 'ellipsoid' needs either axes = [a, b, c] (all > 0) or reduced_volume = v "
                                 "(0 < v < 1) with kind = 'prolate' | 'oblate'")
            if self.reduced_volume is not None and self.kind is None:
                raise ValueError("shape = 'ellipsoid' with reduced_volume needs kind = 'prolate' or 'oblate'")
        if self.perturbation and self.shape in ("sphere", "ellipsoid"):
            axes = self.semi_axes()
            r_min, r_scale = min_radial_extent(axes, self.perturbation), min(axes)
            if r_min < 0.05 * r_scale:
                raise ValueError(f"perturbation: the radius R + Σ A_lm Y_lm falls to {r_min:.3g} (< 5 % of "
                                 f"{r_scale:g}) in some direction: the surface would fold; reduce the amplitudes")
        if self.shape != "ellipsoid" and (self.reduced_volume is not None or self.kind is not None):
            raise ValueError("reduced_volume and kind describe an ellipsoid: they need shape = 'ellipsoid'")
        if self.shape == "file" and not self.path:
            raise ValueError("shape = 'file' needs path = 'mesh.stl' (STL/OBJ/PLY/VTU/Gmsh)")
        if self.shape == "file" and self.perturbation:
            raise ValueError("perturbation is only available for shape = 'sphere' or 'ellipsoid'")
        return self

    def semi_axes(self) -> tuple[float, float, float]:
        """The semi-axes of the unperturbed sphere or ellipsoid (``axes``, or the spheroid of ``reduced_volume``)."""
        if self.shape == "sphere":
            return (self.radius,) * 3
        if self.axes is not None:
            return tuple(self.axes)
        return spheroid_axes(self.reduced_volume, self.kind, self.radius)


class TimeConfig(_Strict):
    """``[time]``: step τ up to t_end (or max_steps) with a registered scheme: "bdf2" (variable-step BDF2, second
    order; the default) or "euler" (the paper's backward Euler, first order); docs/numerics.md §15.
    adaptive = true (the default) controls τ by the estimated local error: tol is the relative RMS error allowed
    per step, dt the first step, dt_min/dt_max the bounds, controller the step-size rule. The paper's scheme is
    ``scheme = "euler"``, ``adaptive = false`` (with ``[mesh] motion = "bgn"``). on_failure = "halve_dt" retries a
    failed step with τ/2 (at most max_halvings times in a run) and keeps the smaller τ."""

    dt: Annotated[float, Field(gt=0, le=1.0)] = 1e-3
    """The time step τ (adaptive: the first step)."""
    t_end: NonNegative = 10.0
    """End time of the run."""
    max_steps: Annotated[int, Field(ge=0)] | None = None
    """Optional cap on the number of accepted steps."""
    scheme: str = "bdf2"
    """Time scheme, a registered one: "bdf2" (variable-step BDF2, second order) or "euler" (backward Euler, first order)."""
    adaptive: bool = True
    """Control τ by the embedded local-error estimate (both schemes)."""
    tol: Annotated[float, Field(gt=0, lt=1)] = 1e-3
    """Adaptive: relative RMS local error allowed per step (in X·ν, V and β)."""
    dt_min: Annotated[float, Field(gt=0, le=1.0)] = 1e-7
    """Adaptive: the smallest step."""
    dt_max: Annotated[float, Field(gt=0, le=1.0)] = 0.1
    """Adaptive: the largest step."""
    controller: Literal[tuple(CONTROLLERS)] = "i"
    """Adaptive: the step-size rule, "i" (elementary) or "pi" (PI controller H211b)."""
    startup_levels: Annotated[int, Field(ge=0, le=12)] | None = None
    """Fixed τ: take the first step as m + 1 steps τ/2^m, τ/2^m, …, τ/2 (a graded start through the initial layer; docs/numerics.md §15.4). Default: the scheme's (bdf2: 4, euler: 0, the paper's), 0 with motion = "bgn"."""
    on_failure: Literal["stop", "halve_dt"] = "stop"
    """A failed step stops the run ("stop") or is retried from its start with τ/2 ("halve_dt")."""
    max_halvings: Annotated[int, Field(ge=1, le=20)] = 4
    """``halve_dt``: at most this many halvings in a run."""

    @field_validator("scheme")
    @classmethod
    def _registered_scheme(cls, v):
        if v not in scheme_names():
            raise ValueError(f"must be one of {scheme_names()}")
        return v

    @model_validator(mode="after")
    def _dt_bounds(self):
        if self.adaptive and not self.dt_min <= self.dt <= self.dt_max:
            raise ValueError(f"adaptive steps need dt_min <= dt <= dt_max: dt_min = {self.dt_min:g}, "
                             f"dt = {self.dt:g}, dt_max = {self.dt_max:g}")
        return self


class MeshConfig(_Strict):
    """``[mesh]``: how the nodes of Γ_h move, a choice of the space discretisation independent of the scheme
    (docs/numerics.md §15.1): motion = "area" (normal velocity plus the tangential gradient field that keeps the
    local area; the default) or "bgn" (Barrett–Garcke–Nürnberg: ΔX^{n+1} normal; the paper's). initial_passes BGN
    passes with V = 0 redistribute the initial nodes tangentially before t = 0."""

    motion: str = "area"
    """Mesh motion, a registered one: "area" (local-area-preserving, smooth in time) or "bgn" (the paper's; first order in τ)."""
    initial_passes: Annotated[int, Field(ge=0, le=200)] = 3
    """BGN passes with V = 0 on the initial surface before t = 0 (tangential node redistribution)."""
    reparametrize_dt: Annotated[float, Field(gt=0, le=10)] | None = None
    """Simulated time between tangential reparametrisations: one BGN pass with V = 0 moves the nodes and every field is carried to them (docs/numerics.md §15.1); none if unset."""
    tangential_relaxation: Annotated[float, Field(ge=0, le=10)] | None = None
    """motion = "area" only: relaxation time T_r of the nodes toward BGN's distribution, V_o += r/max(T_r, τ) with r one BGN pass's displacement (docs/numerics.md §15.1); unset: 0.01; 0: off."""

    @field_validator("motion")
    @classmethod
    def _registered_motion(cls, v):
        if v not in motion_names():
            raise ValueError(f"must be one of {motion_names()}")
        return v

    @model_validator(mode="after")
    def _relaxation_of_area(self):
        if self.tangential_relaxation and self.motion != "area":
            raise ValueError(f"tangential_relaxation applies to motion = \"area\" only, not {self.motion!r}")
        return self


_CADENCES = {"csv": 1, "vtk": 50, "checkpoint": 100}  # default steps between energy.csv rows / frames / checkpoints


class OutputConfig(_Strict):
    """``[output]``: cadence of energy.csv rows, ParaView frames and checkpoints, in steps (``*_every``; vtk and
    checkpoint: 0 = none / only on exit) or in simulated time (``*_dt``: at the first step at or past each
    multiple, independent of the step sizes); one of the two per output. Defaults: csv every step, vtk every
    50, checkpoint every 100 steps."""

    csv_every: Annotated[int, Field(ge=1)] | None = None
    """Steps between energy.csv rows (default 1; or ``csv_dt``)."""
    csv_dt: Annotated[float, Field(gt=0)] | None = None
    """Simulated time between energy.csv rows (instead of ``csv_every``)."""
    vtk_every: Annotated[int, Field(ge=0)] | None = None
    """Steps between ParaView frames, 0 = none (default 50; or ``vtk_dt``)."""
    vtk_dt: Annotated[float, Field(gt=0)] | None = None
    """Simulated time between ParaView frames (instead of ``vtk_every``)."""
    vtk_subdivision: Annotated[int, Field(ge=0, le=1)] = 1
    """ParaView cells: 1 = one quadratic triangle (VTK_QUADRATIC_TRIANGLE) per element on nodes shared with its neighbours (mesh vertices and edge midpoints), exact for the curved P2 surface and the P2 fields; 0 = one linear triangle per element on the shared mesh vertices (smallest files)."""
    checkpoint_every: Annotated[int, Field(ge=0)] | None = None
    """Steps between checkpoints, 0 = only on exit (default 100; or ``checkpoint_dt``)."""
    checkpoint_dt: Annotated[float, Field(gt=0)] | None = None
    """Simulated time between checkpoints (instead of ``checkpoint_every``)."""
    plot: bool = True
    """Draw energy.png (log–log U_H(t) and E_total(t)) at the end of the run."""

    @model_validator(mode="after")
    def _one_cadence(self):
        for what in _CADENCES:
            if getattr(self, f"{what}_every") is not None and getattr(self, f"{what}_dt") is not None:
                raise ValueError(f"give {what}_every (steps) or {what}_dt (simulated time), not both")
        return self

    def cadence(self, what: str) -> tuple[str, float]:
        """("dt", Δt) or ("every", n) of output ``what`` (csv, vtk, checkpoint)."""
        dt = getattr(self, f"{what}_dt")
        if dt is not None:
            return "dt", dt
        every = getattr(self, f"{what}_every")
        return "every", _CADENCES[what] if every is None else every


class SolverConfig(_Strict):
    """``[solver]``: linear algebra and the area feedback of docs/numerics.md §13."""

    inverse: Literal["pardiso", "umfpack", "sparsecholesky"] = "pardiso"
    """Sparse direct solver (PARDISO from MKL is about 12× faster than UMFPACK here)."""
    strategy: Literal["reuse", "fresh"] = "reuse"
    """"reuse": one analysis per run, GMRES preconditioned with the last factorisation; "fresh": factorise every step."""
    residual_tol: Annotated[float, Field(gt=0, le=1e-2)] = 1e-8
    """Every solve: a relative residual ‖b − Ax‖/‖b‖ above this fails the step (after one refactorisation)."""
    krylov_tol: Annotated[float, Field(gt=0, lt=1e-2)] = 1e-10
    """GMRES tolerance (relative preconditioned residual); reuse only."""
    max_iterations: Annotated[int, Field(ge=2, le=1000)] = 60
    """GMRES iterations before a forced refactorisation; reuse only."""
    refactor_cost: Annotated[float, Field(ge=0, le=1e4)] = 16.0
    """A factorisation's cost in GMRES iterations, for the refactorisation rule (docs/numerics.md §16)."""
    reproducible: bool = True
    """PARDISO's reproducible mode: bit-identical restarts (solves cost about 2×; reuse only)."""
    area_correction: bool = True
    """Area feedback in the inextensibility equation (docs/numerics.md §13)."""
    beta_iterations: Annotated[int, Field(ge=1, le=20)] = 1
    """Picard iterations of the β-step per time step (BE, LH)."""
    min_angle_deg: Annotated[float, Field(ge=0, lt=60)] = 1.0
    """A smaller element angle (degrees) counts as a failed step."""


class ConstraintsConfig(_Strict):
    """``[constraints]``: the enclosed volume (docs/numerics.md §17). volume = "free" (the paper) or "conserve":
    a pressure jump Δp holds V at its initial value, or, with reduced_volume = v, moves the target linearly to the
    volume of reduced volume v (at the initial area) over deflation_time T, then holds it (osmotic deflation).
    volume_compliance c: the regularisation ε = c A₀R_A²/υ of the constraint (its steady volume error is τεΔp)."""

    volume: Literal["free", "conserve"] = "free"
    """"free" (the paper) or "conserve": a pressure jump Δp holds the enclosed volume (docs/numerics.md §17)."""
    reduced_volume: Annotated[float, Field(gt=0, le=1)] | None = None
    """``conserve`` only: move the volume target to reduced volume v at the initial area (with ``deflation_time``)."""
    deflation_time: Annotated[float, Field(gt=0)] | None = None
    """The time T over which the target moves linearly to ``reduced_volume``; then it is held."""
    volume_compliance: Annotated[float, Field(ge=0, le=1e-2)] = 1e-5
    """c in the regularisation ε = c·A₀R_A²/υ of the constraint (a tiny membrane permeability; needed at v = 1)."""
    area_relaxation_time: Annotated[float, Field(ge=0, le=10)] | None = None
    """T_A of the area feedback: 0 restores A₀ in every step; T_A > 0 is a PI loop that returns the area to A₀ in time max(T_A, 2τ) (no 1/τ jumps after a step-size cut, so no floor in the error estimate; docs/numerics.md §13). Unset: 0.02 with time.adaptive = true, 0 at a fixed τ."""

    @model_validator(mode="after")
    def _deflation_keys(self):
        if self.reduced_volume is not None and self.volume != "conserve":
            raise ValueError("reduced_volume needs volume = 'conserve'")
        if (self.reduced_volume is None) != (self.deflation_time is None):
            raise ValueError("reduced_volume = v and deflation_time = T (> 0) go together (the target moves to v "
                             "over T)")
        return self


class RemeshConfig(_Strict):
    """``[remesh]``: a new mesh of the current surface, with every field carried over, when the mesh monitor crosses
    a threshold or every ``every`` steps (docs/remeshing.md). The new mesh has the local size
    h = curvature_resolution/|k|_max within [minh, maxh] (|k|_max the largest principal curvature)."""

    enabled: bool = False
    """Remesh at all (off: the run is exactly the run without this table)."""
    every: Annotated[int, Field(ge=0)] = 0
    """Force a remesh every N accepted steps (0: only when a threshold is crossed)."""
    maxh: Annotated[float, Field(gt=0, le=10)] | None = None
    """Largest element size of the new mesh (unset: ``surface.maxh``)."""
    minh: Annotated[float, Field(gt=0, le=10)] | None = None
    """Smallest element size of the new mesh (unset: maxh/4)."""
    curvature_resolution: Annotated[float, Field(ge=0, le=2)] = 0.3
    """h·|k|_max the new mesh aims at (0: the size maxh everywhere)."""
    max_curvature_resolution: Annotated[float, Field(gt=0, le=10)] = 0.6
    """Remesh when an element larger than 1.5 minh has h·|k|_max above this."""
    min_angle_deg: Annotated[float, Field(ge=0, lt=30)] = 25.0
    """Remesh when the smallest element angle falls below this (degrees; netgen's meshes have ≥ 30°)."""
    max_size_ratio: Annotated[float, Field(gt=1)] = 12.0
    """Remesh when the largest over the smallest element size exceeds this (at least 2·maxh/minh)."""
    history: Literal["transfer", "restart"] = "transfer"
    """What the time scheme keeps: "transfer" carries its history levels to the new mesh, "restart" starts BDF2 again from BDF1."""

    @model_validator(mode="after")
    def _consistent(self):
        if self.maxh is not None and self.minh is not None and self.minh > self.maxh:
            raise ValueError(f"minh = {self.minh:g} must be <= maxh = {self.maxh:g}")
        if self.curvature_resolution and self.max_curvature_resolution <= self.curvature_resolution:
            raise ValueError(f"max_curvature_resolution = {self.max_curvature_resolution:g} must exceed "
                             f"curvature_resolution = {self.curvature_resolution:g} (the new mesh would trigger "
                             "the next remesh at once)")
        return self

    def sizes(self, surface_maxh: float) -> tuple[float, float]:
        """(maxh, minh) with their defaults."""
        maxh = self.maxh if self.maxh is not None else surface_maxh
        return maxh, self.minh if self.minh is not None else maxh / 4


class ContactConfig(_Strict):
    """``[contact]``: self-contact of the membrane (docs/remeshing.md). After every step the smallest distance
    between two sheets (non-neighbouring parts with opposing normals) is written to energy.csv
    (``min_sheet_distance``); below ``fraction``·h the run stops with a one-line message (exit code 3): the models
    have no repulsion, so the sheets would pass through each other."""

    check: bool = True
    """Measure the sheet distance every step and stop at contact."""
    fraction: Annotated[float, Field(gt=0, le=2)] = 0.5
    """Contact: two sheets closer than this times h (the median longest element edge)."""


class MetaConfig(_Strict):
    """``[meta]``: written into the resolved config; ignored on input."""

    lipidflow_version: str = ""
    """The version that wrote the resolved config (ignored on input)."""


class RunConfig(_Strict):
    """A whole run: the TOML file's tables."""

    surface: SurfaceConfig = SurfaceConfig()
    model: SerializeAsAny[ModelSection] = Field(default_factory=lambda: model_config_class("nsh")())
    initial: SerializeAsAny[InitialSection] = Field(
        default_factory=lambda data: initial_config_class(getattr(data.get("model"), "name", "nsh"))())
    time: TimeConfig = TimeConfig()
    mesh: MeshConfig = MeshConfig()
    output: OutputConfig = OutputConfig()
    solver: SolverConfig = SolverConfig()
    constraints: ConstraintsConfig = ConstraintsConfig()
    remesh: RemeshConfig = RemeshConfig()
    contact: ContactConfig = ContactConfig()
    meta: MetaConfig = MetaConfig()

    @model_validator(mode="after")
    def _initial_of_the_model(self):
        if type(self.initial) is not initial_config_class(self.model.name):
            raise ValueError(f"initial: must be the [initial] of model '{self.model.name}' "
                             "(lipidflow.config.initial_config_class)")
        check_initial_values(self.model, self.initial)
        return self

    @model_validator(mode="after")
    def _remesh_sizes(self):
        rc = self.remesh
        maxh, minh = rc.sizes(self.surface.maxh)
        if minh > maxh:
            raise ValueError(f"remesh.minh = {minh:g} must be <= remesh.maxh = {maxh:g}")
        if rc.max_size_ratio < 2 * maxh / minh:
            raise ValueError(f"remesh.max_size_ratio = {rc.max_size_ratio:g} must be >= 2·maxh/minh = "
                             f"{2 * maxh / minh:g} (a new mesh may span maxh/minh)")
        return self

    @model_validator(mode="after")
    def _deflatable(self):
        sc, cc = self.surface, self.constraints
        if (cc.reduced_volume is not None and cc.reduced_volume < 1 and sc.shape == "sphere"
                and not any(p.amplitude for p in sc.perturbation)):
            raise ValueError("constraints.reduced_volume: a sphere (v = 1) cannot lose volume at fixed area; "
                             "perturb it ([surface] perturbation) or start from an ellipsoid")
        return self
