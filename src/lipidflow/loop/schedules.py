"""When a callback or writer acts: after every n-th step, every Δt of simulated time, every Δs of wall time.

A schedule is called once after every accepted step with the simulation and answers whether to act now.
``TimeInterval`` fires at the first step at or past each multiple of its interval, so output does not depend
on the step sizes (the step sizes decide only how close to the multiple it lands)."""
from __future__ import annotations

import math
import time

__all__ = ["Schedule", "IterationInterval", "TimeInterval", "WallTimeInterval"]


class Schedule:
    def __call__(self, sim) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def start(self, sim) -> None:
        """Reset at the start (or resumption) of a run."""


class IterationInterval(Schedule):
    """After every ``interval``-th step (step number divisible by it); 0 = never.

    Parameters
    ----------
    interval : int
        Steps between firings: it fires after the steps whose number (``sim.clock.step``, counted from 0 at
        the initial state, also on resume) is a multiple of ``interval``; 1 = every step, 0 = never.

    Raises
    ------
    ValueError
        If ``interval`` < 0.

    Examples
    --------
    >>> cb = sim.add_callback(lambda s: print(s.clock.step), IterationInterval(10))   # steps 10, 20, …
    """

    def __init__(self, interval: int):
        if interval < 0:
            raise ValueError(f"IterationInterval: interval must be >= 0 (got {interval})")
        self.interval = int(interval)

    def __call__(self, sim) -> bool:
        return bool(self.interval) and sim.clock.step % self.interval == 0

    def __repr__(self):
        return f"IterationInterval({self.interval})"


class TimeInterval(Schedule):
    """At the first step with t ≥ k·``interval`` for each k = 1, 2, … (k counted from t = 0, also on resume).

    The output therefore does not depend on the step sizes; they decide only how close to each multiple it
    lands. A step past several multiples fires once.

    Parameters
    ----------
    interval : float
        Simulated time between firings.

    Raises
    ------
    ValueError
        Unless ``interval`` > 0.

    Notes
    -----
    t ≥ k·``interval`` is tested to a relative 1e-12 (and an absolute 1e-14), so that a step that lands on the
    multiple up to round-off fires. On resume the next multiple after the current t is the next firing.

    Examples
    --------
    >>> cb = sim.add_callback(lambda s: print(s.clock.t), TimeInterval(0.1))   # first steps at or past 0.1, 0.2, …
    """

    def __init__(self, interval: float):
        if not interval > 0:
            raise ValueError(f"TimeInterval: interval must be > 0 (got {interval})")
        self.interval = float(interval)
        self._next = self.interval

    def start(self, sim) -> None:
        k = math.floor(sim.clock.t / self.interval * (1 + 1e-12) + 1e-12)
        self._next = (k + 1) * self.interval

    def __call__(self, sim) -> bool:
        t = sim.clock.t
        if t >= self._next * (1 - 1e-12) - 1e-14:
            self.start(sim)
            return True
        return False

    def __repr__(self):
        return f"TimeInterval({self.interval:g})"


class WallTimeInterval(Schedule):
    """After the first step at least ``seconds`` of wall time after the previous firing (or the start).

    Parameters
    ----------
    seconds : float
        Wall time between firings, in seconds. The clock starts at the construction and again at the start of
        the run.

    Raises
    ------
    ValueError
        Unless ``seconds`` > 0.
    """

    def __init__(self, seconds: float):
        if not seconds > 0:
            raise ValueError(f"WallTimeInterval: seconds must be > 0 (got {seconds})")
        self.seconds = float(seconds)
        self._last = time.perf_counter()

    def start(self, sim) -> None:
        self._last = time.perf_counter()

    def __call__(self, sim) -> bool:
        now = time.perf_counter()
        if now - self._last >= self.seconds:
            self._last = now
            return True
        return False

    def __repr__(self):
        return f"WallTimeInterval({self.seconds:g} s)"
