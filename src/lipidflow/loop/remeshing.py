"""Remeshing in the run loop (``[remesh]``; issue 22, docs/remeshing.md): a mesh monitor after every accepted
step and, when a threshold is crossed (or every N steps), a new mesh of the current surface with the state carried
over (:mod:`lipidflow.geometry.remesh`, :mod:`lipidflow.timestepping.transfer`).

The monitor's three numbers (energy.csv columns with ``[remesh] enabled``):

* ``min_angle_deg``: the smallest corner-triangle angle (already a diagnostic);
* ``size_ratio`` = max h_T / min h_T (h_T the longest edge of element T): grows where the flow stretches some
  elements and compresses others;
* ``curvature_resolution`` = max h_T |k|_max,T over the elements that are still larger than 1.5 ``minh``
  (|k|_max the largest principal curvature, from II = −∇ν): an element that cannot be refined does not count.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..diagnostics.energies import mesh_quality
from ..geometry.remesh import P2Patches, RemeshError, curvature_magnitude, remesh, surface_from
from ..timestepping.transfer import rebuild_stepper, transfer_state
from .callbacks import RunFailed

__all__ = ["Remesher", "MONITOR_COLUMNS", "monitor"]

MONITOR_COLUMNS = ("size_ratio", "curvature_resolution", "remeshed")


def monitor(surface, minh: float) -> dict:
    """min angle (degrees), size ratio and curvature resolution of ``surface`` (module docstring)."""
    P = surface.vertex_positions()
    edges = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]], axis=1)
    h = np.linalg.norm(edges, axis=2).max(axis=1)
    refinable = h > 1.5 * minh
    kmax = curvature_magnitude(surface)
    res = float((h * kmax)[refinable].max()) if refinable.any() else 0.0
    return {"min_angle_deg": mesh_quality(surface, P)[0], "size_ratio": float(h.max() / h.min()),
            "curvature_resolution": res}


@dataclass
class Remesher:
    """When to remesh and how (``[remesh]``): every ``every`` steps (0: only on a threshold), or when the min angle
    falls below ``min_angle_deg``, the size ratio exceeds ``max_size_ratio`` or the curvature resolution exceeds
    ``max_curvature_resolution``. The new mesh has sizes h = clip(``curvature_resolution``/|k|_max, ``minh``,
    ``maxh``) (``curvature_resolution`` = 0: h = ``maxh`` everywhere, and no curvature threshold). ``history``:
    "transfer" (the scheme keeps its levels) or "restart" (BDF2 restarts from BDF1)."""

    maxh: float
    minh: float
    every: int = 0
    min_angle_deg: float = 25.0
    max_size_ratio: float = 12.0
    max_curvature_resolution: float = 0.6
    curvature_resolution: float = 0.3
    history: str = "transfer"
    sample: int = 3
    log: Callable[[str], None] | None = None
    count: int = 0
    events: list = field(default_factory=list)
    stuck: set = field(default_factory=set)
    rejected: int = 0
    last: dict = field(default_factory=dict)

    def monitor_of(self, sim) -> dict:
        """The monitor's values on the simulation's current surface."""
        return monitor(sim.surface, self.minh)

    def crossed(self, m: dict) -> dict[str, str]:
        """The thresholds the monitor values ``m`` cross: {kind: message}."""
        out = {}
        if m["min_angle_deg"] < self.min_angle_deg:
            out["angle"] = f"min angle {m['min_angle_deg']:.3g} deg < {self.min_angle_deg:g}"
        if m["size_ratio"] > self.max_size_ratio:
            out["size"] = f"size ratio {m['size_ratio']:.3g} > {self.max_size_ratio:g}"
        if self.curvature_resolution > 0 and m["curvature_resolution"] > self.max_curvature_resolution:
            out["curvature"] = f"h|k|max {m['curvature_resolution']:.3g} > {self.max_curvature_resolution:g}"
        return out

    def reason(self, sim) -> str | None:
        """Why to remesh after the step just accepted (None: not now); sets ``last`` to the monitor's values.
        A threshold that the last new mesh did not meet is not acted on again until it is met (no remesh per
        step when the mesher cannot deliver what is asked; run.log says so)."""
        self.last = self.monitor_of(sim)
        if self.every and sim.clock.step % self.every == 0:
            return f"every {self.every} steps"
        crossed = self.crossed(self.last)
        self.stuck &= set(crossed)
        live = [msg for kind, msg in crossed.items() if kind not in self.stuck]
        return live[0] if live else None

    def apply(self, sim, reason: str) -> dict | None:
        """Remesh the current surface and replace the simulation's stepper (module docstring); returns the event:
        step, t, reason, element counts, energy jump, area/volume errors after the restore, wall time. A new mesh
        whose min angle is below both the old one's and ``min_angle_deg`` is rejected (None; run.log says so)."""
        t0 = time.perf_counter()
        old = sim.stepper
        E0, U0 = sim.diagnostics["E_total"], sim.diagnostics["U_H"]
        ne_old = len(sim.surface.vertex_positions())
        patches = P2Patches(old.surface, self.sample)
        c = self.curvature_resolution if self.curvature_resolution > 0 else np.inf
        try:
            res = remesh(patches, self.maxh, self.minh, c, self.sample)
        except RemeshError as exc:
            raise RunFailed(f"step {sim.clock.step}, t={sim.clock.t:.6g}: remesh failed: {exc}") from None
        surface = surface_from(res, {"reference_points": res.points, "reference_triangles": res.triangles})
        quality, before = monitor(surface, self.minh), self.last or self.monitor_of(sim)
        worse = quality["min_angle_deg"] < min(before["min_angle_deg"], self.min_angle_deg)
        if worse:   # never a mesh worse than the one it replaces (the mesher can fail near a sharp fold)
            self.stuck |= set(self.crossed(before)) | {"angle"}
            if self.log is not None:
                self.log(f"step {sim.clock.step}, t={sim.clock.t:.6g}: remesh ({reason}) rejected: the new mesh's "
                         f"min angle {quality['min_angle_deg']:.3g} deg is below the old one's "
                         f"{before['min_angle_deg']:.3g}; the run goes on with the old mesh")
            self.rejected += 1
            return None
        new = rebuild_stepper(old, surface)
        info = transfer_state(old, new, patches, res)
        if self.history == "restart":
            new.history.reset(new.surface)
            if new.estimator is not None:
                new.estimator.reset()
        sim.replace_stepper(new)
        E1, U1 = sim.diagnostics["E_total"], sim.diagnostics["U_H"]
        self.count += 1
        event = {"step": sim.clock.step, "t": sim.clock.t, "reason": reason, "elements": [ne_old, len(res.triangles)],
                 "energy_jump": E1 - E0, "U_H_jump": U1 - U0, **info,
                 "projection_distance": res.max_projection_distance, "wall_s": time.perf_counter() - t0}
        self.events.append(event)
        self.last = self.monitor_of(sim)
        still = self.crossed(self.last)
        if still and self.log is not None:
            self.log(f"step {event['step']}: the new mesh still crosses {', '.join(still.values())}; not acted on "
                     "until it is met (raise the threshold or lower remesh.minh)")
        self.stuck = set(still)
        if self.log is not None:
            self.log(f"step {event['step']}, t={event['t']:.6g}: remeshed ({reason}): {ne_old} -> "
                     f"{len(res.triangles)} elements, E jump {E1 - E0:+.3e}, area {info['area_error']:+.1e}, "
                     f"volume {info['volume_error']:+.1e} (restored: {info['restored']}), {event['wall_s']:.2f} s")
        return event

    def columns(self, remeshed: bool) -> dict:
        return {"size_ratio": self.last.get("size_ratio", float("nan")),
                "curvature_resolution": self.last.get("curvature_resolution", float("nan")),
                "remeshed": int(remeshed)}

    def checkpoint_meta(self) -> dict:
        return {"remeshes": self.count, "remesh_events": self.events, "remesh_stuck": sorted(self.stuck),
                "remeshes_rejected": self.rejected}

    def restore(self, meta: dict) -> None:
        self.count = int(meta.get("remeshes", 0))
        self.events = list(meta.get("remesh_events", []))
        self.stuck = set(meta.get("remesh_stuck", []))
        self.rejected = int(meta.get("remeshes_rejected", 0))

    def summary_items(self) -> dict:
        jumps = [abs(e["energy_jump"]) for e in self.events]
        return {"remeshes": self.count, "remeshes_rejected": self.rejected,
                "remesh_max_energy_jump": max(jumps, default=0.0),
                "remesh_wall_s_mean": (sum(e["wall_s"] for e in self.events) / len(self.events)
                                       if self.events else 0.0)}
