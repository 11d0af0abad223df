"""A stepper on a new mesh of the same surface, with the state carried over (issue 22; docs/remeshing.md).

Every P2/P1 field of the old stepper — V, p̃, d, w, the extra fields (β), every history level the scheme keeps —
is evaluated at the closest points on the old curved elements of the new
vertices and edge midpoints (:class:`~lipidflow.geometry.remesh.P2Patches`) and set as the new P2 (P1) nodal
interpolant. A history level is a nodal value along the ALE trajectory of a point; all levels live on the old
reference mesh, so evaluating them at the same (element, ξ) gives the history of the point now at the new node:
BDF2 goes on with its full history (the error estimate restarts: :func:`transfer_state`). Then

* the area and volume are restored to their values before the remesh by a normal shift δN,
  δ = a + b(κ − κ̄) (κ = tr ∇_Cν; the second function changes the area at fixed volume), Newton to 1e-13; near a
  sphere the two cannot be restored independently (:func:`restore_area_volume`): then the area is, or the volume
  when it is constrained (the area feedback of the following steps removes the rest);
* H^n is the new mesh's own curvature (the motion's (B3)/(F3) with e = 0: an interpolated H differs from it by
  O(h²), which the next step would see as a jump); its history levels are shifted by the same correction, so
  the differences the scheme extrapolates from are the transferred ones;
* K_h is recomputed; clock, A₀, the area feedback's integral, the volume constraint are kept.
"""
from __future__ import annotations

import numpy as np
import ngsolve as ngs

from ..discretization.spaces import BND
from ..geometry.remesh import P2Patches, RemeshResult, set_p2_nodal
from .ale import ALEStepper

__all__ = ["rebuild_stepper", "transfer_state", "restore_area_volume"]


def rebuild_stepper(old: ALEStepper, surface) -> ALEStepper:
    """An ALEStepper for ``surface`` with the options of ``old`` (its own mesh motion and linear solvers; the same
    model, scheme and volume constraint objects)."""
    motion = type(old.motion)()
    relax = getattr(old.motion, "tangential_relaxation", None)
    new = ALEStepper(old.model, surface, old.dt, area_correction=old.area_correction, inverse=old.inverse,
                     field_iterations=old.substeps[0].iterations if old.substeps else 1,
                     solver=old.linear_solver.spawn(), volume=old.volume, scheme=old.scheme, motion=motion,
                     area_relaxation=old.area_relaxation, initial_passes=old.initial_passes,
                     reparametrize_dt=old.reparametrize_dt, tangential_relaxation=relax or 0.0)
    if old.estimator is not None:
        new.enable_error_estimate()
    return new


def _carry(patches: P2Patches, res: RemeshResult, src, dst: ngs.GridFunction) -> None:
    """dst ← the nodal interpolant of the old field ``src`` (GridFunction or CF on the old mesh) on the new mesh."""
    mid = patches.evaluate(src, *res.midpoint_source) if dst.space.globalorder == 2 else None
    set_p2_nodal(dst, patches.evaluate(src, *res.vertex_source), mid, res.edges)


#: below this |sin| of the angle between the area and volume rows of the 2×2 system, the surface is too near a
#: sphere to have both restored (module docstring): only one is
INDEPENDENCE = 1e-2


def restore_area_volume(surface, area: float, volume: float, keep: str = "area", tol: float = 1e-13,
                        max_iter: int = 8) -> tuple:
    """Shift ``surface`` by δN, δ = a + b(κ − κ̄) (κ = tr ∇_Cν), so that its area and volume are ``area`` and
    ``volume`` (relative ``tol``). Near a sphere the area and the volume cannot be changed independently by a small
    shift (dA = ∫κδ = (2/R) dV when κ ≡ 2/R; the 2×2 system is singular): then only ``keep`` ("area" or
    "volume") is restored, by a uniform δ. Returns (relative area error, relative volume error, quantities
    restored: "both", "area" or "volume")."""
    mesh = surface.mesh
    N = ngs.GridFunction(surface.displacement.space)
    delta = ngs.GridFunction(surface.displacement.space)
    kappa = -ngs.Trace(surface.shape_operator)          # tr ∇_Cν: the first variation of the area along ν
    which = "both"
    for _ in range(max_iter):
        A, V = surface.area(), surface.volume()
        ea, ev = A / area - 1.0, V / volume - 1.0
        if (abs(ea) < tol or which == "volume") and (abs(ev) < tol or which == "area"):
            break
        N.Set(surface.normal, definedon=mesh.Boundaries(BND))
        Nn = ngs.InnerProduct(N, surface.normal)
        kbar = float(surface.integrate(kappa)) / A
        phis = (ngs.CF(1.0), kappa - kbar)
        J = np.array([[float(surface.integrate(phi * Nn * kappa)) / A for phi in phis],
                      [float(surface.integrate(phi * Nn)) / V for phi in phis]])
        rows = J / np.linalg.norm(J, axis=1)[:, None]
        if which == "both" and abs(np.linalg.det(rows)) < INDEPENDENCE:
            which = keep
        if which == "both":
            a, b = np.linalg.solve(J, [-ea, -ev])
        else:
            i = 0 if which == "area" else 1
            a, b = -(ea, ev)[i] / J[i, 0], 0.0
        delta.Set((a + b * (kappa - kbar)) * N, definedon=mesh.Boundaries(BND))
        surface.move(delta.vec)
    return surface.area() / area - 1.0, surface.volume() / volume - 1.0, which


def transfer_state(old: ALEStepper, new: ALEStepper, patches: P2Patches, res: RemeshResult) -> dict:
    """Carry the state of ``old`` (on the mesh of ``patches``) to ``new`` (on ``res``'s mesh; module docstring).
    Returns what it did: area and volume errors after the restore, the normal shift it took."""
    so, sn = old.state, new.state
    A_old, V_old = old.surface.area(), old.surface.volume()
    restored = restore_area_volume(new.surface, A_old, V_old, keep="volume" if old.volume is not None else "area")
    pairs = [(so.V, sn.V), (so.p, sn.p), (so.d, sn.d), (old.w, new.w), (so.H, sn.H)]
    pairs += [(so.fields[k], sn.fields[k]) for k in so.fields]
    for name, levels in old.history.levels.items():
        pairs += list(zip(levels, new.history.levels[name]))
    for src, dst in pairs:
        _carry(patches, res, src, dst)
    # H^n: the new mesh's own curvature; the H levels keep their transferred differences from H^n
    H_own = new.motion.initial_curvature(new.surface, new.Xs, new.Ss, new.inverse)
    correction = H_own.vec.CreateVector()
    correction.data = H_own.vec - sn.H.vec
    sn.H.vec.data = H_own.vec
    for gf in new.history.levels.get("H", []):
        gf.vec.data += correction
    h_old, h_new = old.history, new.history
    h_new.areas, h_new.volumes, h_new.taus, h_new.filled = (list(h_old.areas), list(h_old.volumes),
                                                           list(h_old.taus), h_old.filled)
    if new.estimator is not None:
        # the estimate starts afresh: transferred levels carry the O(h³) transfer error into q^{n+1} − q̂, a part
        # that does not shrink with τ (LH, tol 1e-4, a remesh every 3 steps: τ fell from 4e-3 to 4e-7)
        new.estimator.reset()
    if new.gauss is not None:
        new.gauss.update()
    new.clock.step, new.clock.t = old.clock.step, old.clock.t
    new.tau.Set(old.dt)
    new.tau_prev.Set(old.dt_previous)
    new.alphas = old.alphas
    sn.A0, sn.dissipation, sn.volume_target = so.A0, so.dissipation, so.volume_target
    sn.pressure_jump, sn.pressure_power = so.pressure_jump, so.pressure_power
    new.area_integral = new._area_integral_next = old.area_integral
    return {"area_error": restored[0], "volume_error": restored[1], "restored": restored[2]}
