"""Helpers of the discrete-identity checks (BE ≡ LH, LH(2/3) ≡ NSH), shared by tests/physics/test_order_models.py
and validation/consistency.py: paired steppers on equal surfaces, the assembled systems as scipy/numpy arrays."""
import numpy as np
import ngsolve as ngs

from lipidflow.geometry.harmonics import real_harmonic_cf
from lipidflow.geometry.surfaces import Perturbation, sphere
from lipidflow.timestepping.ale import ALEStepper

__all__ = ["PERT", "beta0", "coo", "rel", "positions", "pair", "assembled"]

PERT = [Perturbation(5, 3, 0.4)]


def xhat():
    X = ngs.CF((ngs.x, ngs.y, ngs.z))
    return X / ngs.Norm(X)


def beta0():
    """A non-uniform β⁰ so that every ∇β term of the stresses and the molecular force is exercised."""
    return 2.0 / 3.0 + 0.05 * real_harmonic_cf(2, 1, xhat())


def coo(mat):
    import scipy.sparse as sp

    i, j, v = mat.COO()
    return sp.csr_matrix((np.asarray(v), (np.asarray(i), np.asarray(j))), shape=(mat.height, mat.width))


def rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def positions(st):
    return st.surface.vertex_positions()


def pair(model_a, model_b, beta0, maxh=0.4, tau=5e-3, stepper=ALEStepper):
    sa, sb = sphere(1.0, maxh, PERT), sphere(1.0, maxh, PERT)
    a, b = stepper(model_a, sa, tau), stepper(model_b, sb, tau)
    for st in (a, b):    # a model without β (NSH) starts from its own fields
        st.initialize(**({"beta": beta0} if "beta" in st.state.fields else {}))
    return a, b


def assembled(st):
    """Fluid system (on Γ_h^n with the current β) and β-step system, as scipy/numpy arrays."""
    with ngs.TaskManager():
        st.system.a.Assemble()
        st.system.f.Assemble()
    out = {"A": coo(st.system.a.mat), "f": st.system.f.vec.FV().NumPy().copy()}
    if st.substeps:
        m = st.substeps[0]
        m.phi_n.vec.data = st.state.fields["beta"].vec
        m.phi_lag.vec.data = st.state.fields["beta"].vec
        m.a.Assemble()
        m.f.Assemble()
        out.update(Ab=coo(m.a.mat), fb=m.f.vec.FV().NumPy().copy())
    return out
