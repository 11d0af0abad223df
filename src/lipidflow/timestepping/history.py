"""The time histories a multistep scheme keeps: u^{n−1}, …, u^{n+1−k} of every quantity, the areas, volumes and
step sizes of those levels, and their restart arrays."""
from __future__ import annotations

import numpy as np
import ngsolve as ngs

from ..discretization.redistribution import bgn_pass
from ..discretization.spaces import BND
from ..discretization.surface_ops import G, grad_s

__all__ = ["History", "carry_to_new_nodes"]


class History:
    """``depth`` older levels of each function in ``current`` (name → GridFunction of u^n). ``filled`` counts the
    valid ones (0 after the start or a reparametrisation: the scheme then starts with its lower-order members)."""

    def __init__(self, current: dict, depth: int):
        self.current, self.depth = current, depth
        self.levels = {name: [ngs.GridFunction(gf.space, f"{name}_{i + 1}") for i in range(depth)]
                       for name, gf in current.items()}
        self.areas: list[float] = []
        self.volumes: list[float] = []
        self.taus: list[float] = []
        self.filled = 0

    def reset(self, surface) -> None:
        """No history; the levels hold copies of the current values (finite, so that 0·u is 0)."""
        for name, lv in self.levels.items():
            for gf in lv:
                gf.vec.data = self.current[name].vec
        self.areas, self.volumes, self.taus, self.filled = [], [], [], 0

    def push(self, area: float, volume: float, tau: float) -> None:
        """u^n (the current values, before the step overwrites them) becomes level 1; τ_n the step just taken."""
        for name, lv in self.levels.items():
            for i in range(len(lv) - 1, 0, -1):
                lv[i].vec.data = lv[i - 1].vec
            if lv:
                lv[0].vec.data = self.current[name].vec
        self.areas = [area, *self.areas][: self.depth]
        self.volumes = [volume, *self.volumes][: self.depth]
        self.taus = [tau, *self.taus][: self.depth]
        self.filled = min(self.filled + 1, self.depth)

    def arrays(self) -> dict:
        out = {f"hist_{name}_{i}": np.array(gf.vec.FV().NumPy()) for name, lv in self.levels.items()
               for i, gf in enumerate(lv)}
        pad = lambda xs: [*xs, *([0.0] * (self.depth - len(xs)))]   # noqa: E731
        out["hist_scalars"] = np.array([float(self.filled), *pad(self.areas), *pad(self.volumes), *pad(self.taus)])
        return out

    def load(self, arrays: dict) -> None:
        if self.depth == 0:
            return
        for name, lv in self.levels.items():
            for i, gf in enumerate(lv):
                gf.vec.FV().NumPy()[:] = arrays[f"hist_{name}_{i}"]
        sc = [float(x) for x in arrays["hist_scalars"]]
        k, n = self.depth, int(sc[0])
        self.filled = n
        self.areas, self.volumes, self.taus = sc[1:1 + n], sc[1 + k:1 + k + n], sc[1 + 2 * k:1 + 2 * k + n]


def carry_to_new_nodes(surface, Xs, Ss, inverse: str, carry: dict, passes: int = 1) -> None:
    """Move the nodes tangentially by ``passes`` BGN passes with V = 0 and carry each function of ``carry`` to the
    new nodes, q ← q + ∇q·r (the field at the node's new position; docs/numerics.md §15.1)."""
    bnd = surface.mesh.Boundaries(BND)
    for _ in range(passes):
        _, r = bgn_pass(surface, Xs, Ss, inverse)
        new = {}
        for name, q in carry.items():   # q(x + r) on the old nodes, before they move
            tmp = ngs.GridFunction(q.space)
            shift = G(q) * r if q.dim > 1 else ngs.InnerProduct(grad_s(q), r)
            tmp.Set(q + shift, definedon=bnd)
            new[name] = tmp
        surface.move(r.vec)
        for name, q in carry.items():
            q.vec.data = new[name].vec
