"""docs/remeshing.md's numbers on the new mesh itself (no time stepping, ≈ 30 s):

1. U_H of the new mesh's own curvature (the area motion's (B3) with e = 0) on the paper surface (l = 5, m = 3,
   amplitude 0.5) at maxh 0.3 / 0.2 / 0.15: before the remesh, with the edge midpoints at the closest points of
   the old surface, and with the normal-consistent midpoints (the default);
2. the edge lengths netgen's STL mesher makes for a requested size: the unit sphere at maxh 0.45 with h = 0.12
   asked everywhere (curvature_resolution 0.12, |k| = 1).

    cd validation && ../.venv/bin/python remesh_midpoints.py
"""
import copy

import numpy as np

from lipidflow.discretization.spaces import scalar_p2, vector_p2
from lipidflow.geometry import remesh as R
from lipidflow.geometry import surfaces
from lipidflow.timestepping.motion import AreaMotion


def own_U(srf) -> float:
    H = AreaMotion().initial_curvature(srf, vector_p2(srf.mesh), scalar_p2(srf.mesh), "pardiso")
    return float(srf.integrate(0.1 * H * H))


if __name__ == "__main__":
    print("| maxh | U_H before | closest-point midpoints | normal-consistent midpoints |\n|---|---|---|---|")
    for maxh in (0.3, 0.2, 0.15):
        s = surfaces.sphere(1.0, maxh, [surfaces.Perturbation(5, 3, 0.5)])
        P = R.P2Patches(s)
        res = R.remesh(P, maxh, maxh / 4, np.inf)
        projected = copy.copy(res)
        projected.midpoints = P.position(*res.midpoint_source)
        print(f"| {maxh} | {own_U(s):.2f} | {own_U(R.surface_from(projected)):.2f} | "
              f"{own_U(R.surface_from(res)):.2f} |", flush=True)
    s = surfaces.sphere(1.0, 0.45)
    n = R.surface_from(R.remesh(R.P2Patches(s), 0.45, 0.05, 0.12))
    V = n.vertex_positions()
    e = np.linalg.norm(V[:, [1, 2, 0]] - V, axis=2)
    print(f"\nunit sphere, h = 0.12 asked: mean edge {e.mean():.3f} ({e.mean() / 0.12:.2f}×), "
          f"mean longest edge {e.max(axis=1).mean():.3f}")
