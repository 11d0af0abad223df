"""Callbacks of the run loop: the base class, failure checks, the τ-halving failure policy."""
from __future__ import annotations

import math
from typing import Callable

__all__ = ["Callback", "FunctionCallback", "RunFailed", "default_checks", "finite_values", "no_inverted_elements",
           "MinAngle", "HalveDt"]


class RunFailed(RuntimeError):
    """The run stopped on a numerical failure (message names step, t and what failed)."""


class Callback:
    """Something the loop calls after accepted steps (when its schedule fires), with start and finish hooks.

    ``checkpoint_meta``/``restore`` carry its own state through a checkpoint (flat JSON keys);
    ``summary_items`` adds to summary.json. Subclass it and override the hooks needed; every hook of the base
    class does nothing. A plain function ``fn(sim)`` passed to
    :meth:`~lipidflow.loop.simulation.Simulation.add_callback` is wrapped in a :class:`FunctionCallback`.

    Notes
    -----
    The hooks, as :class:`~lipidflow.loop.simulation.Simulation` calls them:

    - ``start(sim)``: when :meth:`~lipidflow.loop.simulation.Simulation.run` starts (or resumes), before the
      first step;
    - ``__call__(sim)``: after an accepted step when the callback's schedule fires (and at the end of a
      finished run for one registered with ``final=True`` that did not act at the last step);
    - ``finish(sim, status)``: when the run ends, whatever its status;
    - ``checkpoint_meta()`` / ``restore(meta)``: the callback's state in and out of a checkpoint;
    - ``summary_items()``: entries of summary.json at the end.

    Examples
    --------
    >>> class MinUH(Callback):
    ...     def __init__(self):
    ...         self.U_min = float("inf")
    ...     def __call__(self, sim):
    ...         self.U_min = min(self.U_min, sim.diagnostics["U_H"])
    ...     def checkpoint_meta(self):
    ...         return {"U_H_min": self.U_min}
    ...     def restore(self, meta):
    ...         self.U_min = meta.get("U_H_min", self.U_min)
    ...     def summary_items(self):
    ...         return {"U_H_min": self.U_min}
    >>> cb = sim.add_callback(MinUH())        # every step
    """

    def on_remesh(self, sim) -> None:
        """Called after a remesh replaced the simulation's stepper (``sim.surface`` and ``sim.state`` are new)."""
        pass

    def start(self, sim) -> None:
        """Called when :meth:`~lipidflow.loop.simulation.Simulation.run` starts (or resumes), before the first step.

        Parameters
        ----------
        sim : Simulation
            The simulation (its initial or restored state).
        """
        pass

    def __call__(self, sim) -> None:
        """Called after an accepted step when the schedule fires (and at the end for ``final`` callbacks).

        Parameters
        ----------
        sim : Simulation
            The simulation, after the step (``sim.clock``, ``sim.diagnostics``, ``sim.row`` are up to date).
        """
        pass

    def finish(self, sim, status: str) -> None:
        """Called when the run ends, whatever its status.

        Parameters
        ----------
        sim : Simulation
            The simulation.
        status : str
            "finished", "failed" or "interrupted" (still "running" if another exception ended the run).
        """
        pass

    def checkpoint_meta(self) -> dict:
        """The callback's own state for a checkpoint.

        Returns
        -------
        dict
            Flat JSON-serialisable keys, merged with those of the other parts into one dict (pick unique keys).
            The base class returns {}.
        """
        return {}

    def restore(self, meta: dict) -> None:
        """Take the callback's state back from a checkpoint.

        Parameters
        ----------
        meta : dict
            The whole checkpoint metadata (:meth:`~lipidflow.loop.simulation.Simulation.checkpoint_meta`),
            with this callback's keys among the others'.
        """
        pass

    def summary_items(self) -> dict:
        """Entries to add to summary.json at the end of the run.

        Returns
        -------
        dict
            Keys and JSON-serialisable values. The base class returns {}.
        """
        return {}


class FunctionCallback(Callback):
    """A plain function ``fn(sim)`` as a callback."""

    def __init__(self, fn: Callable):
        self.fn = fn

    def __call__(self, sim) -> None:
        self.fn(sim)

    def __repr__(self):
        return f"FunctionCallback({getattr(self.fn, '__name__', self.fn)!r})"


# ---------------------------------------------------------------------------------------------- checks
def finite_values(sim, diag: dict) -> str | None:
    bad = [k for k, v in diag.items() if not math.isfinite(v)]
    return f"non-finite {', '.join(bad)}" if bad else None


def no_inverted_elements(sim, diag: dict) -> str | None:
    if diag["inverted_elements"]:
        return (f"{diag['inverted_elements']} inverted element(s) (min angle {diag['min_angle_deg']:.3g} deg); "
                "reduce time.dt")
    return None


class MinAngle:
    """The mesh quality bound: the smallest element angle must stay ≥ ``min_angle_deg``."""

    def __init__(self, min_angle_deg: float):
        self.min_angle_deg = min_angle_deg

    def __call__(self, sim, diag: dict) -> str | None:
        if diag["min_angle_deg"] < self.min_angle_deg:
            return (f"mesh quality collapsed: min angle {diag['min_angle_deg']:.3g} deg < solver.min_angle_deg = "
                    f"{self.min_angle_deg:g}")
        return None


def default_checks(min_angle_deg: float) -> list[Callable]:
    return [finite_values, no_inverted_elements, MinAngle(min_angle_deg)]


# ---------------------------------------------------------------------------------------------- policy
class HalveDt:
    """Failure policy: retry a failed step from its start with τ/2, at most ``max_halvings`` times in a run;
    the smaller τ is kept. Each retry is reported through ``log``."""

    def __init__(self, max_halvings: int, log: Callable[[str], None] | None = None):
        self.max_halvings, self.halvings = max_halvings, 0
        self.log = log or (lambda _msg: None)

    def retry(self, sim, exc: RunFailed, snapshot) -> bool:
        if self.halvings >= self.max_halvings:
            raise RunFailed(f"{exc} (after {self.halvings} halvings of dt)") from None
        sim.stepper.load_state(snapshot)
        self.halvings += 1
        sim.stepper.set_dt(sim.stepper.dt / 2)
        self.log(f"step {sim.clock.step + 1}, t={sim.clock.t:.6g}: {exc}; retrying with dt={sim.stepper.dt:.6g}")
        return True

    def checkpoint_meta(self) -> dict:
        return {"halvings": self.halvings}

    def restore(self, meta: dict) -> None:
        self.halvings = int(meta.get("halvings", 0))

    def summary_items(self) -> dict:
        return {"dt_halvings": self.halvings}
