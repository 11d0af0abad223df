"""The restart format of the stepper: numpy copies of every DOF vector (lifted fields, geometry, histories) and
the scalars, clock among them; loading is bitwise."""
from __future__ import annotations

import numpy as np

__all__ = ["stepper_arrays", "solver_arrays", "load_stepper"]


def stepper_arrays(stepper) -> dict:
    """Everything a restart of ``stepper`` (an ALEStepper) needs."""
    st = stepper.state
    out = st.arrays()
    meta = stepper.surface.meta
    if "reference_points" in meta:    # a remeshed surface: its reference mesh is part of the state
        out["mesh_points"] = np.asarray(meta["reference_points"], dtype=float)
        out["mesh_triangles"] = np.asarray(meta["reference_triangles"], dtype=np.int64)
        out["mesh_orientation"] = np.array([stepper.surface.orientation])
    out["w"] = np.array(stepper.w.vec.FV().NumPy())
    out["scalars"] = np.array([st.A0, stepper.tau.Get(), stepper.tau_prev.Get(), float(stepper.clock.step),
                               float(st.dissipation)])
    out["clock"] = np.array([stepper.clock.t, st.volume_target, st.pressure_jump, st.pressure_power])
    out.update(stepper.history.arrays())
    out["area_feedback"] = np.array([stepper.area_integral])
    if stepper.volume is not None:
        out.update(stepper.volume.arrays())
    if stepper.estimator is not None:
        out.update(stepper.estimator.arrays())
    return out


def solver_arrays(stepper) -> dict:
    """The state of the stepper's linear solvers: the fluid system's, the field sub-steps', the mesh motion's."""
    out = stepper.linear_solver.arrays("linsolve")
    for sub in stepper.substeps:
        out.update(sub.solver.arrays(f"linsolve_{sub.spec.name}"))
    for name, solver in stepper.motion.solvers().items():
        out.update(solver.arrays(name))
    return out


def load_stepper(stepper, arrays: dict) -> None:
    """Inverse of :func:`stepper_arrays`: geometry, V^n, d^n, H^n, p̃^n, w^n, the extra fields and the histories,
    the clock, then K_h."""
    st = stepper.state
    st.load(arrays)
    A0, tau, tau_prev, steps, diss = arrays["scalars"]
    st.A0 = float(A0)
    stepper.tau.Set(float(tau))
    stepper.tau_prev.Set(float(tau_prev))
    stepper.clock.step = int(steps)
    st.dissipation = float(diss)
    if "w" in arrays:
        stepper.w.vec.FV().NumPy()[:] = arrays["w"]
    else:   # Euler checkpoints before the one stepper: w^n = V^n − d^n/τ_{n−1}
        stepper.w.vec.data = st.V.vec - (1.0 / float(tau_prev)) * st.d.vec
    if "clock" in arrays:   # checkpoints before the volume constraint (issue 12) have no clock
        stepper.clock.t, st.volume_target, st.pressure_jump, st.pressure_power = (float(x) for x in arrays["clock"])
    stepper.history.load(arrays)
    stepper.area_integral = stepper._area_integral_next = (
        float(arrays["area_feedback"][0]) if "area_feedback" in arrays else 0.0)
    if stepper.volume is not None:
        stepper.volume.load(arrays)
    stepper.linear_solver.load(arrays, "linsolve")
    for sub in stepper.substeps:
        sub.solver.load(arrays, f"linsolve_{sub.spec.name}")
    for name, solver in stepper.motion.solvers().items():
        solver.load(arrays, name)
    if stepper.estimator is not None:
        stepper.estimator.load(arrays)
    if stepper.gauss is not None:
        stepper.gauss.update()
