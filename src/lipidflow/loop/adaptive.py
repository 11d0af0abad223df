"""Error-controlled step sizes (``time.adaptive = true``; docs/numerics.md §15.3)."""
from __future__ import annotations

import math
from typing import Callable

from .callbacks import Callback

__all__ = ["AdaptiveDt"]


class AdaptiveDt(Callback):
    """Accept a step if its estimated local error ``err`` (the stepper's ``local_error``, a relative RMS error)
    is ≤ ``tol``, else recompute it from its start; either way the next τ is

        τ_new = τ · min(grow, max(shrink, safety · (tol/err)^{1/(k+1)})),   clipped to [dt_min, dt_max],

    k the order of the scheme, and shortened so that t_end is hit without a sliver step. A step at dt_min is
    accepted whatever its error (reported as ``dt_min_accepts``). So is a retry whose estimate fell by less than
    (τ_retry/τ)^{(k+1)/2} (half the order) from the rejected attempt's (``stalled_accepts``): the estimate then has a
    part that does not shrink with τ, which more rejections cannot remove (measured: the area feedback of BDF2,
    (α₀A₀ + α₁Aⁿ + α₂Aⁿ⁻¹)/(τÃ), puts a term ∝ area drift/τ into V, whose Milne estimate then tends to a constant
    as τ → 0; without this rule it drove τ to dt_min; docs/numerics.md §15.3). While the history is too short
    for an estimate (the first k steps) τ stays as given.
    """

    def __init__(self, tol: float, dt_min: float, dt_max: float, order: int, *, safety: float = 0.9,
                 grow: float = 2.0, shrink: float = 0.2, log: Callable[[str], None] | None = None):
        self.tol, self.dt_min, self.dt_max, self.order = tol, dt_min, dt_max, order
        self.safety, self.grow, self.shrink = safety, grow, shrink
        self.rejected = 0
        self.dt_min_accepts = 0
        self.stalled_accepts = 0
        self._attempt: tuple[float, float] | None = None    # (τ, err) of the rejected attempt of this step
        self.log = log or (lambda _msg: None)

    def _proposal(self, tau: float, err: float | None) -> float:
        if err is None:
            return tau
        fac = self.grow if err == 0 else self.safety * (self.tol / err) ** (1.0 / (self.order + 1))
        return min(self.dt_max, max(self.dt_min, tau * min(self.grow, max(self.shrink, fac))))

    def judge(self, sim, snapshot) -> bool:
        """After an attempted step: True to accept it (τ of the next step set), False after restoring
        ``snapshot`` and setting a smaller τ for the retry."""
        st = sim.stepper
        tau = st.dt
        err = st.local_error
        new = self._proposal(tau, err)
        if err is not None and err > self.tol:
            prev = self._attempt
            stalled = prev is not None and err > prev[1] * (tau / prev[0]) ** ((self.order + 1) / 2)
            if stalled:
                self.stalled_accepts += 1
                self.log(f"step {sim.clock.step + 1}: local error {err:.3g} > tol {self.tol:g}, but it fell only "
                         f"from {prev[1]:.3g} when τ fell from {prev[0]:.3g} to {tau:.3g}; accepted")
            elif tau > self.dt_min * (1 + 1e-12):
                st.load_state(snapshot)
                st.set_dt(min(new, tau * self.safety))
                self.rejected += 1
                self._attempt = (tau, err)
                return False
            else:
                self.dt_min_accepts += 1
                self.log(f"step {sim.clock.step + 1}: local error {err:.3g} > tol {self.tol:g} at dt_min; accepted")
        self._attempt = None
        t_new = sim.clock.t + tau
        remaining = sim.t_end - t_new
        if remaining > 0:
            new = remaining / math.ceil(remaining / new - 1e-9)   # equal steps to t_end, no sliver
        st.set_dt(max(min(new, self.dt_max), min(self.dt_min, remaining)) if remaining > 0 else new)
        return True

    def checkpoint_meta(self) -> dict:
        return self.summary_items()

    def restore(self, meta: dict) -> None:
        self.rejected = int(meta.get("rejected_steps", 0))
        self.dt_min_accepts = int(meta.get("dt_min_accepts", 0))
        self.stalled_accepts = int(meta.get("stalled_accepts", 0))
        self._attempt = None

    def summary_items(self) -> dict:
        return {"rejected_steps": self.rejected, "dt_min_accepts": self.dt_min_accepts,
                "stalled_accepts": self.stalled_accepts}
