"""Error-controlled step sizes (``time.adaptive = true``; docs/numerics.md §15.3)."""
from __future__ import annotations

import math
from typing import Callable

from .callbacks import Callback

__all__ = ["AdaptiveDt", "CONTROLLERS"]

#: ``time.controller``: the elementary (I) controller and the PI controller H211b
CONTROLLERS = {"i": "elementary", "pi": "H211b"}


class AdaptiveDt(Callback):
    """Error-controlled step sizes: accept a step if its estimated local error is ≤ ``tol``, else recompute it.

    ``err`` is the stepper's ``local_error`` (a relative RMS error). A step with err ≤ ``tol`` is accepted,
    otherwise it is recomputed from its start; either way the next τ is::

        τ_new = τ · min(grow, max(shrink, safety · (tol/err)^{1/(k+1)})),   clipped to [dt_min, dt_max],

    k the order of the scheme, and shortened so that t_end is hit without a sliver step (equal steps to t_end).
    Passed as ``Simulation(..., controller=)``, which switches the stepper's error estimate on
    (``time.adaptive = true``).

    Parameters
    ----------
    tol : float
        The relative RMS local error allowed per step (``time.tol``).
    dt_min, dt_max : float
        The bounds of τ (``time.dt_min``, ``time.dt_max``).
    order : int
        The order k of the scheme (the stepper's ``order``: 1 Euler, 2 BDF2).
    safety : float, default 0.9
        Safety factor of the proposal; a retry is also at most ``safety`` · τ.
    grow : float, default 2.0
        Largest factor by which τ may grow in one step (also the factor for err = 0).
    shrink : float, default 0.2
        Smallest factor by which τ may shrink in one step.
    log : callable, optional
        ``log(message)`` for the steps accepted above ``tol`` (None: not logged).

    Attributes
    ----------
    rejected : int
        Rejected attempts (``rejected_steps`` in summary.json).
    dt_min_accepts : int
        Steps accepted at dt_min above ``tol``.
    stalled_accepts : int
        Retries accepted above ``tol`` because their estimate stalled.

    Notes
    -----
    A step at dt_min is accepted whatever its error (reported as ``dt_min_accepts``). So is a retry whose
    estimate fell by less than (τ_retry/τ)^{(k+1)/4} (a quarter of the local order) from the rejected attempt's
    (``stalled_accepts``): the estimate then has a part that does not shrink with τ, which more rejections
    cannot remove (measured: the per-step area rule, ``constraints.area_relaxation_time = 0``, puts a term ∝ area
    drift/τ into V, whose Milne estimate then tends to a constant as τ → 0; without this rule it drove τ to
    dt_min; docs/numerics.md §15.3). The adaptive default T_A = 0.02 has no such floor (§13): with it the rule did
    not fire on the paper experiment at maxh 0.5 … 0.2, t ≤ 1; it stays for configs that set T_A = 0. With half the order, (τ_retry/τ)^{(k+1)/2}, the rule also fired on retries in
    the start-up whose estimate fell as τ^1.5 (2 accepts each at maxh 0.5 and 0.2 with the defaults, t ≤ 1).
    While the history is too short for an estimate (the first k steps) τ stays as given, apart from the
    shortening at t_end.

    Examples
    --------
    >>> stepper = ALEStepper(model, surface, dt=1e-3, scheme="bdf2", motion="area")
    >>> controller = AdaptiveDt(tol=1e-3, dt_min=1e-7, dt_max=0.1, order=stepper.order)
    >>> sim = Simulation(model, surface, stepper, t_end=1.0, controller=controller)
    """

    def __init__(self, tol: float, dt_min: float, dt_max: float, order: int, *, safety: float = 0.9,
                 grow: float = 2.0, shrink: float = 0.2, log: Callable[[str], None] | None = None,
                 controller: str = "i"):
        if controller not in CONTROLLERS:
            raise ValueError(f"time.controller must be one of {sorted(CONTROLLERS)} (got {controller!r})")
        self.tol, self.dt_min, self.dt_max, self.order = tol, dt_min, dt_max, order
        self.safety, self.grow, self.shrink = safety, grow, shrink
        self.controller = controller
        self._accepted: tuple[float, float] | None = None   # (τ, err) of the last accepted step (PI memory)
        self.rejected = 0
        self.dt_min_accepts = 0
        self.stalled_accepts = 0
        self._attempt: tuple[float, float] | None = None    # (τ, err) of the rejected attempt of this step
        self.log = log or (lambda _msg: None)

    def _proposal(self, tau: float, err: float | None, accepted: bool = False) -> float:
        """The next τ: the elementary rule, or after an accepted step with the PI controller H211b (Söderlind 2003,
        b = 4): τ (tol/err)^{1/(4k')} (tol/err_prev)^{1/(4k')} (τ/τ_prev)^{−1/4}, k' = k + 1."""
        if err is None:
            return tau
        kp = self.order + 1
        if err == 0:
            fac = self.grow
        elif self.controller == "pi" and accepted and self._accepted is not None and self._accepted[1] > 0:
            tau_prev, err_prev = self._accepted
            fac = self.safety * ((self.tol / err) * (self.tol / err_prev)) ** (1.0 / (4 * kp)) * (tau / tau_prev) ** -0.25
        else:
            fac = self.safety * (self.tol / err) ** (1.0 / kp)
        return min(self.dt_max, max(self.dt_min, tau * min(self.grow, max(self.shrink, fac))))

    def judge(self, sim, snapshot) -> bool:
        """Judge an attempted step: accept it, or restore its start for a retry with a smaller τ.

        Parameters
        ----------
        sim : Simulation
            The simulation, after the attempt (``sim.stepper.local_error`` its estimate; ``sim.clock`` at its
            end; restoring ``snapshot`` puts it back).
        snapshot : dict
            The stepper's ``state_arrays()`` from before the attempt.

        Returns
        -------
        bool
            True to accept it (τ of the next step set), False after restoring ``snapshot`` and setting a smaller
            τ for the retry, min(τ_new, safety · τ).
        """
        st = sim.stepper
        tau = st.dt
        err = st.local_error
        new = self._proposal(tau, err, accepted=err is None or err <= self.tol)
        if err is not None and err > self.tol:
            prev = self._attempt
            stalled = prev is not None and err > prev[1] * (tau / prev[0]) ** ((self.order + 1) / 4)
            if stalled:
                self.stalled_accepts += 1
                self.log(f"step {sim.clock.step}: local error {err:.3g} > tol {self.tol:g}, but it fell only "
                         f"from {prev[1]:.3g} when τ fell from {prev[0]:.3g} to {tau:.3g}; accepted")
            elif tau > self.dt_min * (1 + 1e-12):
                st.load_state(snapshot)
                st.set_dt(max(self.dt_min, min(new, tau * self.safety)))  # never a retry below dt_min
                self.rejected += 1
                self._attempt = (tau, err)
                return False
            else:
                self.dt_min_accepts += 1
                self.log(f"step {sim.clock.step}: local error {err:.3g} > tol {self.tol:g} at dt_min; accepted")
        self._attempt = None
        if err is not None:
            self._accepted = (tau, err)
        t_new = sim.clock.t            # the stepper's clock is at the end of the accepted step
        remaining = sim.t_end - t_new
        if remaining > 0:
            new = remaining / math.ceil(remaining / new - 1e-9)   # equal steps to t_end, no sliver
        st.set_dt(max(min(new, self.dt_max), min(self.dt_min, remaining)) if remaining > 0 else new)
        return True

    def checkpoint_meta(self) -> dict:
        """The counters for a checkpoint.

        Returns
        -------
        dict
            The same as :meth:`summary_items`.
        """
        return {**self.summary_items(), "controller_last": list(self._accepted) if self._accepted else None}

    def restore(self, meta: dict) -> None:
        """Take the counters back from a checkpoint.

        Parameters
        ----------
        meta : dict
            The checkpoint metadata; a missing counter is 0.
        """
        self.rejected = int(meta.get("rejected_steps", 0))
        self.dt_min_accepts = int(meta.get("dt_min_accepts", 0))
        self.stalled_accepts = int(meta.get("stalled_accepts", 0))
        self._attempt = None
        last = meta.get("controller_last")
        self._accepted = tuple(last) if last else None

    def summary_items(self) -> dict:
        """The counters for summary.json.

        Returns
        -------
        dict
            ``rejected_steps``, ``dt_min_accepts`` and ``stalled_accepts``.
        """
        return {"rejected_steps": self.rejected, "dt_min_accepts": self.dt_min_accepts,
                "stalled_accepts": self.stalled_accepts}
