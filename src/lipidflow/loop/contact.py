"""Self-contact in the run loop (``[contact]``; issue 22, docs/remeshing.md): after every accepted step the smallest
distance between two sheets of the membrane (non-neighbouring parts with opposing normals,
:mod:`lipidflow.geometry.contact`) goes to energy.csv as ``min_sheet_distance``; below ``fraction`` · h the run
stops with a one-line message (exit code 3; the last checkpoint is kept): nothing in the model keeps two sheets
apart, so a run on would go on through itself."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.contact import surface_contact
from .callbacks import RunFailed

__all__ = ["ContactCheck", "CONTACT_COLUMNS"]

CONTACT_COLUMNS = ("min_sheet_distance",)


@dataclass
class ContactCheck:
    """Contact below ``fraction`` · h (h the median longest element edge) stops the run (``rings``: elements within
    that many vertex rings of each other are neighbours, never in contact)."""

    fraction: float = 0.5
    rings: int = 2
    last: float = float("inf")

    def measure(self, sim) -> str | None:
        """Sets ``last`` (the sheet distance); returns the stop message on contact (None otherwise)."""
        s = sim.surface
        P = s.vertex_positions()
        h = float(np.median(np.linalg.norm(P[:, [1, 2, 0]] - P, axis=2).max(axis=1)))
        if not np.isfinite(P).all() or not h > 0:   # a broken state: the loop's finite-values check reports it
            self.last = float("nan")
            return None
        rep = surface_contact(s, h, self.fraction, self.rings)
        self.last = rep.min_distance
        if not rep.touching():
            return None
        where = ", ".join(f"{c:.3g}" for c in rep.location)
        return (f"step {sim.clock.step}, t={sim.clock.t:.6g}: self-contact: two sheets of the membrane "
                f"{rep.min_distance:.3g} apart (< contact.fraction·h = {self.fraction * h:.3g}) near ({where}); "
                "the model has no repulsion: the run stops here (last checkpoint kept)")

    def columns(self) -> dict:
        return {"min_sheet_distance": self.last}
