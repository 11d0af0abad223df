"""The stepper's clock and the wall times of a step."""
from __future__ import annotations

from dataclasses import dataclass

import ngsolve as ngs

from .linsolve import SolveStats

__all__ = ["Clock", "StepTimings"]


@dataclass
class StepTimings:
    """Wall times of one step's parts (s)."""

    substeps: float = 0.0
    assembly: float = 0.0
    analysis: float = 0.0        # pattern compaction + symbolic analysis (reuse strategy: first step only)
    factorization: float = 0.0
    solve: float = 0.0           # triangular solves / Krylov iterations + residual check
    total: float = 0.0
    iterations: int = 0          # preconditioner applications of the fluid solve (1: direct)
    factorized: bool = False     # the fluid matrix of this step was factorised

    @classmethod
    def with_solve(cls, st: SolveStats, **times) -> "StepTimings":
        return cls(analysis=st.analysis, factorization=st.factorization, solve=st.solve,
                   iterations=st.iterations, factorized=st.factorized, **times)


class Clock:
    """Steps taken, the time t^n of the state and the τ of the next step: owned by the stepper (it advances with
    each step and is restored with the state), read by the loop."""

    def __init__(self, tau: ngs.Parameter):
        self.step, self.t, self._tau = 0, 0.0, tau

    @property
    def dt(self) -> float:
        return self._tau.Get()

    def __repr__(self) -> str:
        return f"Clock(step={self.step}, t={self.t!r}, dt={self.dt!r})"
