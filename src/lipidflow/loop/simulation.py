"""The run loop: a clock, the stepper, failure checks, and callbacks/writers each registered with a schedule.

Usage (what :func:`lipidflow.build.build_simulation` does for a config)::

    sim = Simulation(model, surface, stepper, t_end=1.0)
    sim.initialize(beta=2 / 3)
    sim.add_callback(lambda s: print(s.clock.t, s.diagnostics["U_H"]), IterationInterval(10))
    sim.run()          # or: while not sim.done: sim.step()

After every accepted step the loop has ``sim.diagnostics`` (the dict of
:func:`~lipidflow.diagnostics.energies.evaluate`), ``sim.row`` (the energy.csv row) and ``sim.timings``; then each
registered callback whose schedule fires is called with the simulation.
"""
from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import dataclass
from typing import Callable

from ..diagnostics.record import EnergyLedger, EnergyRecord
from ..timestepping.ale import ALEStepper, Clock, SolveError
from .callbacks import Callback, FunctionCallback, RunFailed, default_checks
from .schedules import IterationInterval, Schedule

__all__ = ["Simulation", "Clock", "RunFailed"]


@dataclass
class _Entry:
    callback: Callback
    schedule: Schedule
    final: bool
    last_step: int = -1


class Simulation:
    """Steps ``stepper`` to ``t_end`` (or ``max_steps``) with failure checks, a failure policy and callbacks.

    The ``checks`` run after each step before it is accepted; a failed check or a failed solve raises
    :class:`RunFailed` unless ``failure_policy`` restores the state and retries the step. After every accepted
    step the simulation has ``diagnostics``, ``row`` and ``timings``; then each registered callback whose
    schedule fires is called with the simulation (in the order of registration).
    :func:`~lipidflow.build.build_simulation` builds one from a config; by hand, make the model, the surface
    and the stepper, then :meth:`initialize` (or :meth:`restore`), :meth:`add_callback` and :meth:`run` (or
    :meth:`step`).

    Parameters
    ----------
    model : Model
        The model the stepper advances.
    surface : Surface
        The evolving surface the stepper moves.
    stepper : ALEStepper
        The time stepper (any scheme and mesh motion); its τ is the first step, its clock the run's clock.
    t_end : float
        End time of the run (keyword-only, as all the following).
    max_steps : int, optional
        Cap on the number of accepted steps (None: no cap).
    min_angle_deg : float, default 1.0
        The mesh-quality bound of the default checks: a smaller element angle (degrees) fails the step.
    checks : list of callable, optional
        Functions ``check(sim, diagnostics) -> message | None`` applied after each step before it is accepted;
        a message fails the step. Default (None): finite values, no inverted element, min angle ≥
        ``min_angle_deg``.
    failure_policy : optional
        What to do with a failed step, e.g. :class:`~lipidflow.loop.callbacks.HalveDt`: its
        ``retry(sim, exc, snapshot)`` restores the state and returns True to retry (None: the failure stands).
    controller : optional
        A step-size controller, e.g. :class:`~lipidflow.loop.adaptive.AdaptiveDt`: its ``judge(sim, snapshot)``
        accepts or rejects each step by its local error. It switches the stepper's error estimate on.
    remesher : optional
        A :class:`~lipidflow.loop.remeshing.Remesher`: after every accepted step it reads the mesh monitor and,
        when it says so, replaces the stepper by one on a new mesh (:meth:`replace_stepper`); energy.csv then has
        the monitor's columns and ``remeshed``.
    contact : optional
        A :class:`~lipidflow.loop.contact.ContactCheck`: after every accepted step (and remesh) the sheet distance
        goes to energy.csv (``min_sheet_distance``); on contact the step's row and callbacks are written, then
        :class:`RunFailed` is raised.

    Attributes
    ----------
    clock : Clock
        The stepper's clock: steps taken, simulated time t and the τ of the next step.
    state : lipidflow.discretization.state.State
        The stepper's fields at the current time (``V``, ``H``, ``p``, ``fields[name]``, …).
    diagnostics : dict
        The diagnostics of the current state (:func:`~lipidflow.diagnostics.energies.evaluate`: energies,
        dissipation, area, volume, mesh quality, field statistics).
    row : dict
        The energy.csv row of the last accepted step (of step 0 after :meth:`initialize`).
    timings : dict
        The timings.csv row of the last accepted step.
    status : str
        "new", "running", "finished", "failed" or "interrupted".
    message : str
        Why the run failed or was interrupted ("" otherwise).
    resumed_from : int or None
        The step restored from a checkpoint (None for a new run).

    Examples
    --------
    See the module docstring.
    """

    def __init__(self, model, surface, stepper: ALEStepper, *, t_end: float, max_steps: int | None = None,
                 min_angle_deg: float = 1.0, checks: list[Callable] | None = None, failure_policy=None,
                 controller=None, remesher=None, contact=None):
        self.model, self.surface, self.stepper = model, surface, stepper
        self.remesher, self.contact = remesher, contact
        self.state = stepper.state
        self.t_end, self.max_steps = float(t_end), max_steps
        self.checks = default_checks(min_angle_deg) if checks is None else list(checks)
        self.failure_policy = failure_policy
        self.controller = controller   # AdaptiveDt: accepts or rejects each step by its local error
        if controller is not None and stepper.estimator is None and getattr(controller, "needs_estimate", True):
            stepper.enable_error_estimate()
        from .contact import CONTACT_COLUMNS
        from .remeshing import MONITOR_COLUMNS

        self.record = EnergyRecord(model, surface, self.state, (*(MONITOR_COLUMNS if remesher is not None else ()),
                                                                *(CONTACT_COLUMNS if contact is not None else ())))
        self.ledger = EnergyLedger()
        self.entries: list[_Entry] = []
        self.diagnostics: dict = {}
        self.row: dict = {}
        self.timings: dict = {}
        self.status = "new"
        self.message = ""
        self.resumed_from: int | None = None
        self._stop: str | None = None
        self._contact_stop: str | None = None
        self._wall_offset, self._t0_wall = 0.0, time.perf_counter()

    @property
    def clock(self) -> Clock:
        """The stepper's clock (step, t, dt): one clock, advanced by the stepper and restored with its state."""
        return self.stepper.clock

    # ------------------------------------------------------------------ set-up
    def add_callback(self, callback, schedule: Schedule | None = None, *, final: bool = False) -> Callback:
        """Register ``callback`` to run when ``schedule`` fires after an accepted step.

        Parameters
        ----------
        callback : Callback or callable
            A :class:`~lipidflow.loop.callbacks.Callback` or a function ``fn(sim)`` (wrapped in a
            :class:`~lipidflow.loop.callbacks.FunctionCallback`).
        schedule : Schedule, optional
            When it acts (None: every step, ``IterationInterval(1)``).
        final : bool, default False
            Also run it when the run finishes (status "finished"), if it did not run at the last step.

        Returns
        -------
        Callback
            The registered callback (the wrapper, for a function).
        """
        cb = callback if isinstance(callback, Callback) else FunctionCallback(callback)
        self.entries.append(_Entry(cb, schedule or IterationInterval(1), final))
        return cb

    def initialize(self, **initial) -> None:
        """Set the initial state and its diagnostics row (step 0).

        Parameters
        ----------
        **initial
            Passed to ``stepper.initialize``: ``velocity``, ``angular_velocity``, ``beta``, … (see
            :meth:`~lipidflow.timestepping.ale.ALEStepper.initialize`; defaults: V⁰ = 0, the fields' declared
            initial values).

        Raises
        ------
        ValueError
            From the stepper, for an initial value of a field the model does not have.

        Notes
        -----
        The clock is reset to step 0, t = 0; ``diagnostics``, ``row`` and the energy ledger start from this state.
        """
        self.stepper.initialize(**initial)
        if hasattr(self.controller, "initial_dt"):      # a graded start (loop/startup.py)
            self.stepper.set_dt(self.controller.initial_dt())
        self._evaluate()
        self.row = self.record.row(0, 0.0, self.stepper.dt, self.diagnostics, 0.0, 0.0, self._monitor(False))
        self.ledger = EnergyLedger(self.diagnostics["E_total"])

    def restore(self, arrays: dict, meta: dict) -> None:
        """Continue from a checkpoint.

        Parameters
        ----------
        arrays : dict
            The stepper's arrays (of ``stepper.state_arrays()``).
        meta : dict
            The metadata of :meth:`checkpoint_meta`: clock, energy ledger, wall time and the parts' own keys.

        Notes
        -----
        Register the callbacks first: each registered callback, the failure policy and the controller get
        ``restore(meta)``. The diagnostics are re-evaluated on the restored state.
        """
        self.stepper.load_state(arrays)   # the clock with it
        self.ledger = EnergyLedger(meta["E_prev"], meta["max_increase"], meta.get("E_prev_levels", ()))
        self._wall_offset = float(meta.get("wall_time_s", 0.0))
        self.resumed_from = self.clock.step
        for e in self.entries:
            e.callback.restore(meta)
        for part in (self.failure_policy, self.controller, self.remesher):
            if part is not None:
                part.restore(meta)
        self._evaluate()
        if self.remesher is not None:
            self.remesher.last = {}

    def checkpoint_meta(self) -> dict:
        """What a resumption needs besides the state arrays: clock, energy ledger, wall time, the callbacks'.

        Returns
        -------
        dict
            ``step``, ``t``, ``E_prev``, ``max_increase``, ``wall_time_s``, then the ``checkpoint_meta()`` of every
            callback, of the failure policy and of the controller (one flat dict).
        """
        meta = {"step": self.clock.step, "t": self.clock.t, "E_prev": self.ledger.E_prev,
                "E_prev_levels": list(self.ledger.older), "max_increase": self.ledger.max_increase,
                "wall_time_s": self.wall_time()}
        for part in (*(e.callback for e in self.entries), self.failure_policy, self.controller, self.remesher):
            if part is not None:
                meta.update(part.checkpoint_meta())
        return meta

    # ------------------------------------------------------------------ stepping
    def wall_time(self) -> float:
        """Wall time of the run in seconds, including that of the run it was resumed from.

        Returns
        -------
        float
            Seconds since the start of :meth:`run` (before it: since the construction), plus the checkpoint's
            ``wall_time_s`` after :meth:`restore`.
        """
        return self._wall_offset + time.perf_counter() - self._t0_wall

    @property
    def done(self) -> bool:
        """Whether t has reached ``t_end`` (to a relative 1e-12) or the step count ``max_steps``."""
        c = self.clock
        return not (c.t < self.t_end * (1 - 1e-12) - 1e-14 and (self.max_steps is None or c.step < self.max_steps))

    def request_stop(self, reason: str) -> None:
        """Stop before the next step: :meth:`run` then raises KeyboardInterrupt (status "interrupted", message
        ``"<reason> at step n, t=…; resume with --resume"``; the checkpoint writer, if registered, writes on exit).
        A run that is done after the current step finishes normally; :meth:`step` does not look at the request."""
        self._stop = reason

    def _monitor(self, remeshed: bool) -> dict:
        """The remesher's and the contact check's energy.csv columns ({} without them)."""
        out = {}
        if self.remesher is not None:
            if not self.remesher.last:    # at the start or after a restore: the monitor of this state
                self.remesher.last = self.remesher.monitor_of(self)
            out.update(self.remesher.columns(remeshed))
        if self.contact is not None:
            self._contact_stop = self.contact.measure(self)
            out.update(self.contact.columns())
        return out

    def replace_stepper(self, stepper: ALEStepper) -> None:
        """Go on with ``stepper`` (on a new mesh, its state carried over): the surface, state and energy record
        follow it, the diagnostics are re-evaluated and every callback's ``on_remesh(sim)`` hook is called."""
        self.stepper, self.state, self.surface = stepper, stepper.state, stepper.surface
        self.record.surface, self.record.state = stepper.surface, stepper.state
        self._evaluate()
        for e in self.entries:
            e.callback.on_remesh(self)

    def _evaluate(self) -> float:
        t0 = time.perf_counter()
        self.diagnostics = self.record.evaluate()
        return time.perf_counter() - t0

    def _try_step(self):
        """One attempt: the stepper's step plus the checks; raises RunFailed naming step, t and what failed."""
        n, t_next = self.clock.step + 1, self.clock.t + self.stepper.dt
        try:
            tim = self.stepper.step()
        except SolveError as exc:
            raise RunFailed(f"step {n}, t={t_next:.6g}: {exc}") from None
        t_diag = self._evaluate()
        for check in self.checks:
            msg = check(self, self.diagnostics)
            if msg:
                raise RunFailed(f"step {n}, t={t_next:.6g}: {msg}")
        return tim, t_diag

    def step(self) -> None:
        """Take one accepted step (retried by the failure policy if it fails), record it, run the callbacks.

        A step rejected by the controller is recomputed from its start with the smaller τ the controller set.
        After acceptance the clock, the energy ledger, ``row`` and ``timings`` are updated, then every callback
        whose schedule fires is called.

        Raises
        ------
        RunFailed
            If the solve or a check fails and there is no failure policy, or the policy gives up (its message
            names the step, t and what failed).

        Notes
        -----
        Unlike :meth:`run`, ``step`` does not look at :attr:`done` or :meth:`request_stop`, and calls no
        ``start`` or ``finish`` hook.
        """
        policy, ctrl = self.failure_policy, self.controller
        while True:
            keep = policy is not None or getattr(ctrl, "needs_snapshot", ctrl is not None)
            snapshot = self.stepper.state_arrays() if keep else None
            try:
                tim, t_diag = self._try_step()
            except RunFailed as exc:
                if policy is None or not policy.retry(self, exc, snapshot):
                    raise
                continue
            if ctrl is None or ctrl.judge(self, snapshot):
                break
        c, d = self.clock, self.diagnostics   # the stepper advanced the clock
        dt = self.stepper.dt_previous
        resid = self.ledger.residual(d["E_total"], dt, d["dissipation"], d["pressure_power"], self.stepper.alphas)
        self.ledger.accept(d["E_total"])
        remeshed = False
        if self.remesher is not None:
            reason = self.remesher.reason(self)
            if reason:
                E_before = d["E_total"]
                remeshed = self.remesher.apply(self, reason) is not None
                d = self.diagnostics
                self.ledger.shift(d["E_total"] - E_before)    # the energy law holds between remeshes
        self.row = self.record.row(c.step, c.t, dt, d, resid, d["area"] / self.state.A0 - 1.0,
                                   self._monitor(remeshed))
        self.timings = {"step": c.step, "t_assembly": tim.assembly, "t_analysis": tim.analysis,
                        "t_factorization": tim.factorization, "t_solve": tim.solve, "t_substeps": tim.substeps,
                        "t_step": tim.total, "t_diagnostics": t_diag, "krylov_iterations": tim.iterations,
                        "factorized": int(tim.factorized)}
        for e in self.entries:
            if e.schedule(self):
                e.callback(self)
                e.last_step = c.step
        if self._contact_stop:
            raise RunFailed(self._contact_stop)

    def run(self) -> str:
        """Step until done.

        The schedules and callbacks are started first (``start(sim)``, in order of registration); at the end
        the ``final`` callbacks that did not act at the last step are called (finished runs only), and every
        callback's ``finish(sim, status)`` is called whatever the outcome.

        Returns
        -------
        str
            ``"finished"`` (also in :attr:`status`).

        Raises
        ------
        RunFailed
            A numerical failure (status "failed", :attr:`message` its text).
        KeyboardInterrupt
            Status "interrupted": SIGINT/SIGTERM finish the current step first, a second one stops at once;
            also after :meth:`request_stop`.

        Notes
        -----
        The signal handlers are installed only when ``run`` is called in the main thread (Python allows them
        nowhere else, e.g. not in a dask worker), and restored afterwards.
        """
        def graceful(signum, frame):
            if self._stop is not None:  # second signal: stop now
                raise KeyboardInterrupt
            self.request_stop(signal.Signals(signum).name)

        # Python allows signal handlers only in the main thread (a dask worker runs its tasks in another one)
        main = threading.current_thread() is threading.main_thread()
        old = {sig: signal.signal(sig, graceful) for sig in (signal.SIGINT, signal.SIGTERM)} if main else {}
        self._t0_wall = time.perf_counter()
        self.status = "running"
        for e in self.entries:
            e.schedule.start(self)
            e.callback.start(self)
        exc_out = None
        try:
            while not self.done:
                if self._stop:
                    raise KeyboardInterrupt
                self.step()
            self.status = "finished"
            for e in self.entries:
                if e.final and e.last_step != self.clock.step:
                    e.callback(self)
        except RunFailed as exc:
            self.status, self.message, exc_out = "failed", str(exc), exc
        except KeyboardInterrupt as exc:
            self.status, exc_out = "interrupted", exc
            self.message = (f"{self._stop or 'SIGINT'} at step {self.clock.step}, t={self.clock.t:.6g}; "
                            "resume with --resume")
        finally:
            for sig, h in old.items():
                signal.signal(sig, h)
            for e in self.entries:
                e.callback.finish(self, self.status)
        if exc_out is not None:
            raise exc_out
        return self.status

    def summary_items(self) -> dict:
        """Summary values of the components (energy law, τ halvings, checkpoint cost, message).

        Returns
        -------
        dict
            ``max_energy_increase``, ``dt_halvings`` and ``rejected_steps`` (0 without a policy or controller),
            ``linear_solver`` (the stepper's solver counts), the ``summary_items()`` of the failure policy, the
            controller and every callback, and ``message`` if there is one.
        """
        out = {"max_energy_increase": self.ledger.max_increase, "dt_halvings": 0, "rejected_steps": 0}
        solver = getattr(self.stepper, "linear_solver", None)
        if solver is not None:   # counts of this process (a resumed run: since its start, plus the checkpoint's)
            out["linear_solver"] = {"strategy": solver.strategy, **solver.summary()}
        for part in (self.failure_policy, self.controller, self.remesher, *(e.callback for e in self.entries)):
            if part is not None:
                out.update(part.summary_items())
        if self.message:
            out["message"] = self.message
        return out

    def estimate_steps(self) -> int:
        """Steps at the end if τ stays as it is (for progress bars).

        Returns
        -------
        int
            The current step plus the steps of size τ to ``t_end``, at most ``max_steps``.
        """
        n = self.clock.step + int(math.ceil(max(self.t_end - self.clock.t, 0.0) / self.stepper.dt - 1e-9))
        return min(n, self.max_steps) if self.max_steps is not None else n
