"""A graded start for fixed-step runs (docs/numerics.md §15.4).

The paper experiment starts at rest with a curvature far from equilibrium: the dissipation rises from 0 to its peak
within t ≈ 0.008 and the solution has a layer of that width. A fixed τ ≥ 0.0025 does not resolve it, and the
layer's error then dominates the max-norm error of U_H(t) up to t ≈ 0.1: self-convergence on [0.05, 0.5] gave
EOC 1.54 (BDF2, NSH, maxh 0.3, τ = 0.01 … 0.0025) and 1.27 from 0.0025 to 0.00125, with the largest difference
at t = 0.05, against EOC 1.90 and 1.97 on [0.1, 0.5] (validation/time_accuracy_startup.md). The graded start takes
the first step τ as m + 1 steps τ/2^m, τ/2^m, τ/2^{m−1}, …, τ/2: each next step is the time t reached (until
t = τ), so step ratios stay ≤ 2 (variable-step BDF2 is zero-stable for ratios < 1 + √2) and the run is on the
grid t = nτ from step m + 1 on.
"""
from __future__ import annotations

__all__ = ["GradedStart"]


class GradedStart:
    """The step-size rule of a fixed-τ run with ``levels`` = m halvings at the start (m = 0: τ throughout).

    Stateless: the next step is min(t, τ) while t < τ, so a run resumed during the start continues it."""

    needs_snapshot = False     # never rejects a step
    needs_estimate = False

    def __init__(self, dt: float, levels: int):
        self.dt, self.levels = float(dt), int(levels)

    def initial_dt(self) -> float:
        return self.dt / 2 ** self.levels

    def judge(self, sim, snapshot) -> bool:
        """Set the next step: t while t < τ, τ once t = τ; afterwards τ is left alone (a failure policy's smaller τ
        is kept)."""
        t = sim.clock.t
        if t < self.dt * (1 - 1e-12):
            sim.stepper.set_dt(t)
        elif t <= self.dt * (1 + 1e-12):
            sim.stepper.set_dt(self.dt)
        return True

    def checkpoint_meta(self) -> dict:
        return {}

    def restore(self, meta: dict) -> None:
        pass

    def summary_items(self) -> dict:
        return {"startup_levels": self.levels}
