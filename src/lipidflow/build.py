"""The one place that turns a RunConfig into Surface, Model, Stepper and Simulation (with its writers).

The loop and the stepper take objects, never the config: a user who builds them by hand
(:class:`~lipidflow.loop.simulation.Simulation`) gets the same run."""
from __future__ import annotations

from pathlib import Path

import ngsolve as ngs

from ._version import __version__
from .config import ConfigError, RunConfig
from .geometry import surfaces
from .geometry.initial_fields import initial_field_cf
from .io.checkpoint import config_fingerprint, load_checkpoint
from .io.rundir import RunDir
from .io.writers import (CheckpointWriter, EnergyWriter, PlotWriter, Progress, SummaryWriter, TimingsWriter,
                         VTKWriter)
from .loop import AdaptiveDt, GradedStart, HalveDt, IterationInterval, Simulation, TimeInterval
from .loop.contact import ContactCheck
from .loop.remeshing import Remesher
from .models import get_model
from .timestepping.ale import ALEStepper
from .timestepping.constraints import VolumeConstraint
from .timestepping.linsolve import make_linear_solver

__all__ = ["build_surface", "build_model", "build_stepper", "build_simulation", "available_inverse",
           "build_volume_constraint", "SUMMARY_EVERY"]

SUMMARY_EVERY = 50  # steps between "running" summary.json updates


def build_surface(cfg: RunConfig) -> surfaces.Surface:
    """Build the initial surface Γ_0 of ``[surface]``.

    Parameters
    ----------
    cfg : RunConfig
        The config; its ``[surface]`` table is used.

    Returns
    -------
    Surface
        :func:`~lipidflow.geometry.surfaces.sphere` (``radius``), :func:`~lipidflow.geometry.surfaces.ellipsoid`
        (the semi-axes of ``axes`` or of ``reduced_volume`` and ``kind``), both of mesh size ``maxh`` with the
        ``perturbation`` terms, or :func:`~lipidflow.geometry.surfaces.from_file` (``path``).

    Raises
    ------
    ConfigError
        If the mesh file of ``surface.path`` is missing, unreadable or not a closed, manifold, orientable
        triangulation (the message starts with ``surface.path:`` and names the file).
    """
    sc = cfg.surface
    pert = [surfaces.Perturbation(p.l, p.m, p.amplitude) for p in sc.perturbation]
    if sc.shape == "sphere":
        return surfaces.sphere(sc.radius, sc.maxh, pert)
    if sc.shape == "ellipsoid":
        return surfaces.ellipsoid(sc.semi_axes(), sc.maxh, pert)
    from .geometry.meshfile import SurfaceFileError

    try:
        return surfaces.from_file(sc.path)
    except SurfaceFileError as exc:
        raise ConfigError(f"surface.path: {exc}") from None


def build_model(cfg: RunConfig):
    """Build the registered model ``[model] name`` with the config's parameters.

    Parameters
    ----------
    cfg : RunConfig
        The config; its ``[model]`` table is used.

    Returns
    -------
    Model
        An instance of the registered class (e.g.
        :class:`~lipidflow.models.nsh.SurfaceNavierStokesHelfrich` for ``name = "nsh"``) with the model's
        ``Params`` of the table's values.
    """
    return get_model(cfg.model.name)(cfg.model.params())


def available_inverse(name: str) -> str:
    """PARDISO when MKL is loadable, else UMFPACK."""
    if name != "pardiso":
        return name
    try:
        m = ngs.la.SparseMatrixd.CreateFromCOO([0], [0], [1.0], 1, 1)
        m.Inverse(inverse="pardiso")
        return "pardiso"
    except Exception:  # noqa: BLE001
        return "umfpack"


#: T_A of the area feedback of adaptive runs (docs/numerics.md §13): the per-step rule's (drift)/τ gives the error
#: estimate a floor after a step-size cut (stalled accepts); at a fixed τ nothing is cut and the per-step rule stays
ADAPTIVE_AREA_RELAXATION = 0.02


def area_relaxation_time(cfg: RunConfig) -> float:
    """``constraints.area_relaxation_time``, or its default: 0.02 for adaptive runs, 0 at a fixed τ."""
    value = cfg.constraints.area_relaxation_time
    if value is None:
        return ADAPTIVE_AREA_RELAXATION if cfg.time.adaptive else 0.0
    return value


def build_stepper(cfg: RunConfig, model, surface) -> ALEStepper:
    """Build the time stepper of ``[time] scheme`` for ``model`` on ``surface``.

    Parameters
    ----------
    cfg : RunConfig
        The config: ``time.scheme`` and ``time.dt``, the ``[solver]`` and ``[constraints]`` tables.
    model : Model
        The model (:func:`build_model`).
    surface : Surface
        The initial surface (:func:`build_surface`).

    Returns
    -------
    ALEStepper
        The one :class:`~lipidflow.timestepping.ale.ALEStepper`, with the scheme ``time.scheme`` and the motion
        ``mesh.motion`` from their registries, the step τ =
        ``time.dt``, the linear solver of ``[solver]`` (``strategy``, ``inverse``, ``residual_tol``; for
        ``"reuse"`` also ``krylov_tol``, ``max_iterations``, ``refactor_cost``, ``reproducible``),
        ``area_correction``, ``beta_iterations`` and the volume constraint of ``[constraints]`` (None for
        ``volume = "free"``).

    Raises
    ------
    ConfigError
        If ``constraints.reduced_volume`` asks an initial sphere (reduced volume within 1e-4 of 1) to lose
        volume, which it cannot do at fixed area.

    Notes
    -----
    ``solver.inverse = "pardiso"`` falls back to ``"umfpack"`` when PARDISO (MKL) cannot be loaded.
    """
    sv, mc = cfg.solver, cfg.mesh
    inverse = available_inverse(sv.inverse)
    opts = {} if sv.strategy == "fresh" else {
        "krylov_tol": sv.krylov_tol, "max_iterations": sv.max_iterations, "refactor_cost": sv.refactor_cost,
        "reproducible": sv.reproducible}
    solver = make_linear_solver(sv.strategy, inverse, residual_tol=sv.residual_tol, **opts)
    return ALEStepper(model, surface, cfg.time.dt, area_correction=sv.area_correction, inverse=inverse,
                      field_iterations=sv.beta_iterations, solver=solver,
                      volume=build_volume_constraint(cfg, surface), scheme=cfg.time.scheme,
                      motion=mc.motion, area_relaxation=area_relaxation_time(cfg),
                      initial_passes=mc.initial_passes, reparametrize_dt=mc.reparametrize_dt,
                      tangential_relaxation=mc.tangential_relaxation)


#: an initial surface closer than this to v = 1 cannot be deflated (no area-preserving volume change of a sphere)
SPHERE_TOLERANCE = 1e-4


def build_volume_constraint(cfg: RunConfig, surface) -> VolumeConstraint | None:
    """The constraint of ``[constraints]`` (None: the volume is free); ConfigError for a deflation that the
    initial surface cannot do."""
    cc = cfg.constraints
    if cc.volume == "free":
        return None
    if cc.reduced_volume is not None:
        v0 = surfaces.reduced_volume(surface.area(), surface.volume())
        if v0 > 1 - SPHERE_TOLERANCE and cc.reduced_volume < v0:
            raise ConfigError(f"constraints.reduced_volume: the initial surface is a sphere (v = {v0:.6f}), which "
                              "cannot lose volume at fixed area; start from a perturbed sphere or an ellipsoid")
    return VolumeConstraint(cc.reduced_volume, cc.deflation_time or 0.0, cc.volume_compliance)


def build_remesher(cfg: RunConfig, log=None) -> Remesher | None:
    """The :class:`~lipidflow.loop.remeshing.Remesher` of ``[remesh]`` (None unless ``enabled``)."""
    rc = cfg.remesh
    if not rc.enabled:
        return None
    maxh, minh = rc.sizes(cfg.surface.maxh)
    return Remesher(maxh=maxh, minh=minh, every=rc.every, min_angle_deg=rc.min_angle_deg,
                    max_size_ratio=rc.max_size_ratio, max_curvature_resolution=rc.max_curvature_resolution,
                    curvature_resolution=rc.curvature_resolution, history=rc.history, log=log)


def checkpoint_surface(arrays: dict) -> surfaces.Surface:
    """The remeshed surface of a checkpoint (its reference mesh; the displacement is loaded with the state)."""
    from .geometry.remesh import reference_surface

    orientation = float(arrays["mesh_orientation"][0]) if "mesh_orientation" in arrays else 1.0
    return reference_surface(arrays["mesh_points"], arrays["mesh_triangles"], orientation)


def initial_values(cfg: RunConfig, model, surface) -> dict:
    """The keyword arguments of ``Simulation.initialize``: V⁰ of ``[initial]`` and the initial value (a number or a
    CoefficientFunction on ``surface``) of each field of ``model`` that ``[initial]`` gives by name; the others
    start at their declared value."""
    ic = cfg.initial
    declared = {f.name: f.initial for f in model.fields()}
    return {"velocity": ic.velocity, "angular_velocity": ic.angular_velocity,
            **{name: initial_field_cf(value, surface, mean=declared[name])
               for name, value in ic.field_values().items()}}


def _schedule(oc, what: str):
    kind, value = oc.cadence(what)
    return TimeInterval(value) if kind == "dt" else IterationInterval(int(value))


def _resume_checkpoint(cfg: RunConfig, rundir: RunDir):
    """(arrays, meta) of the checkpoint in ``rundir``; ConfigError if it is missing, unreadable or was written by
    a config that differs in a key that determines the trajectory."""
    rundir.check_writable(resume=True)
    try:
        arrays, meta = load_checkpoint(rundir.path)
    except Exception as exc:  # noqa: BLE001 - any unreadable checkpoint is an input error
        raise ConfigError(f"--resume: checkpoint '{rundir / 'checkpoint.npz'}' is unreadable: {exc}") from None
    fp, mine = config_fingerprint(cfg.model_dump(exclude_none=True))
    if meta.get("config_fingerprint") != fp:
        theirs = meta.get("config", {})
        # a key the checkpoint's version did not have (e.g. [constraints]) is no difference at its default value
        _, defaults = config_fingerprint(RunConfig(model=cfg.model).model_dump(exclude_none=True))

        def differs(sec, k):
            a, b = mine.get(sec, {}).get(k), theirs.get(sec, {}).get(k, _MISSING)
            return a != (defaults.get(sec, {}).get(k) if b is _MISSING else b)

        diff = sorted(f"{sec}.{k}" for sec in set(mine) | set(theirs)
                      for k in set(mine.get(sec, {})) | set(theirs.get(sec, {})) if differs(sec, k))
        if diff or not theirs:
            raise ConfigError(f"--resume: checkpoint in '{rundir.path}' was written by another config "
                              f"(differs in: {', '.join(diff) or 'unknown'})")
    return arrays, meta


_MISSING = object()


def build_simulation(cfg: RunConfig, out: Path | str | None = None, *, resume: bool = False, progress: bool = False,
                     callbacks=()) -> Simulation:
    """Build the Simulation of ``cfg``: surface, model, stepper, loop and, with ``out``, the writers.

    With ``out``, every writer of ``[output]`` writes into that folder (energy.csv, timings.csv, ParaView frames,
    checkpoint.npz, summary.json, energy.png). Nothing is written before ``sim.run()``: the folder may be
    prepared after this (empty for a new run; for ``resume`` it must hold a checkpoint of the same config).
    Without ``out`` there are no writers and nothing is written at all.

    Parameters
    ----------
    cfg : RunConfig
        The validated configuration.
    out : str or os.PathLike, optional
        The run folder of the writers (None: no writers).
    resume : bool, default False
        Restore the state, clock and callbacks' state from the checkpoint in ``out`` (which is then required)
        instead of initialising from ``[initial]``.
    progress : bool, default False
        Add a progress bar on stderr.
    callbacks : iterable of (callback, schedule) pairs, default ()
        Extra callbacks, each a :class:`~lipidflow.loop.callbacks.Callback` or a function ``fn(sim)`` with its
        schedule (None: every step). They are registered after the writers of energy.csv, timings.csv and
        ParaView and before the checkpoint, so that their state is in it.

    Returns
    -------
    Simulation
        Initialised from ``[initial]`` (step 0 evaluated) or, with ``resume``, restored; not yet run.

    Raises
    ------
    ConfigError
        If the mesh file is unreadable (:func:`build_surface`), the volume constraint cannot be met
        (:func:`build_stepper`), or, with ``resume``, the checkpoint is unreadable or was written by a config
        that differs in a key that determines the trajectory.
    lipidflow.io.rundir.RunDirError
        With ``resume``, if ``out`` has no checkpoint or is not a folder (:func:`~lipidflow.api.prepare_run`
        checks this first and raises ConfigError).

    See Also
    --------
    lipidflow.api.prepare_run : Also checks and prepares the folder and writes config.toml.

    Notes
    -----
    The callbacks are registered in this order: energy.csv (``[output]`` csv cadence, and at the end of a
    finished run), timings.csv (every step), ParaView (vtk cadence, and at the end of a finished run; none for
    ``vtk_every = 0``), ``callbacks``, the checkpoint (checkpoint cadence), the progress bar, summary.json (at
    the start, every 50 steps and at the end) and energy.png (at the end, if ``output.plot``).
    ``time.on_failure = "halve_dt"`` adds the :class:`~lipidflow.loop.callbacks.HalveDt` failure policy,
    ``time.adaptive`` the :class:`~lipidflow.loop.adaptive.AdaptiveDt` controller (with ``out``, their messages
    go to run.log).

    Examples
    --------
    >>> import lipidflow
    >>> sim = lipidflow.build_simulation(lipidflow.load_config("examples/nsh_sym_demo.toml", {"time.t_end": 0.1}))
    >>> cb = sim.add_callback(lambda s: print(s.clock.t, s.diagnostics["U_H"]), lipidflow.IterationInterval(10))
    >>> sim.run()      # prints t and U_H every 10 steps
    'finished'
    """
    rundir = RunDir(out) if out is not None else None
    ckpt = _resume_checkpoint(cfg, rundir) if resume else None
    surface = build_surface(cfg) if ckpt is None or "mesh_points" not in ckpt[0] else checkpoint_surface(ckpt[0])
    model = build_model(cfg)
    stepper = build_stepper(cfg, model, surface)
    tc, oc = cfg.time, cfg.output
    policy = HalveDt(tc.max_halvings, log=rundir.log if rundir else None) if tc.on_failure == "halve_dt" else None
    # the graded start by default only for motions smooth in time: BGN contracts the node distribution by a fixed
    # factor per *step*, so τ/2^m steps would move the nodes ∝ 2^m/τ (energy residual 31× peak D at τ = 0.0025)
    levels = ((stepper.scheme.startup_levels if stepper.motion.smooth_nodes else 0) if tc.startup_levels is None
              else tc.startup_levels)
    controller = (AdaptiveDt(tc.tol, tc.dt_min, tc.dt_max, stepper.order, log=rundir.log if rundir else None,
                             controller=tc.controller)
                  if tc.adaptive else GradedStart(tc.dt, levels) if levels > 0 else None)
    sim = Simulation(model, surface, stepper, t_end=tc.t_end, max_steps=tc.max_steps,
                     min_angle_deg=cfg.solver.min_angle_deg, failure_policy=policy, controller=controller,
                     remesher=build_remesher(cfg, rundir.log if rundir else None),
                     contact=ContactCheck(cfg.contact.fraction) if cfg.contact.check else None)
    if rundir is not None:
        sim.add_callback(EnergyWriter(rundir / "energy.csv"), _schedule(oc, "csv"), final=True)
        sim.add_callback(TimingsWriter(rundir / "timings.csv"))
        if oc.cadence("vtk") != ("every", 0):
            sim.add_callback(VTKWriter(rundir / "paraview", oc.vtk_subdivision), _schedule(oc, "vtk"), final=True)
    for cb, schedule in callbacks:
        sim.add_callback(cb, schedule)
    if rundir is not None:
        fp, cfgd = config_fingerprint(cfg.model_dump(exclude_none=True))
        sim.add_callback(CheckpointWriter(rundir.path, {"config_fingerprint": fp, "config": cfgd,
                                                        "lipidflow_version": __version__}),
                         _schedule(oc, "checkpoint"))
    if progress:
        sim.add_callback(Progress())
    if rundir is not None:
        sim.add_callback(SummaryWriter(rundir / "summary.json", {"lipidflow_version": __version__}),
                         IterationInterval(SUMMARY_EVERY))
        if oc.plot:
            sim.add_callback(PlotWriter(rundir / "energy.csv", rundir / "energy.png",
                                        title=f"{model.name}: {rundir.path.name}"), IterationInterval(0))
    if ckpt is not None:
        sim.restore(*ckpt)
    else:
        sim.initialize(**initial_values(cfg, model, surface))
    return sim
