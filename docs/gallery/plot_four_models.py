"""
Four models, one perturbed sphere
=================================

The paper's Fig. results compares four models relaxing the same l = 5, m = 3 perturbed sphere: the surface
Navier–Stokes–Helfrich model without (NSH) and with spontaneous curvature H0 = −1.77, the surface Beris–Edwards
model (BE) and the hydrodynamic surface Landau–Helfrich model (LH). Their configs are ``examples/*_demo.toml``;
here all four run on the same coarse mesh with the same fixed time step for a short time, and we overlay the
Helfrich energy :math:`U_H = \\int \\frac{\\kappa}{2} H^2` (the paper's plotted quantity; BE has κ = 2L).
"""

# %%
# The same mesh and step for all four
# -----------------------------------
# Each demo config is loaded with the same overrides: a coarse mesh (``maxh = 0.4``), the paper's backward
# Euler scheme with a fixed step τ = 0.025 (instead of the configs' adaptive BDF2), t_end = 0.5, ParaView frames
# only every 0.25 of simulated time and no energy.png. Everything else (the model parameters, β⁰ = 2/3 for BE
# and LH, V⁰ = 0) comes from the configs.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.ticker import NullFormatter

import lipidflow

examples = Path(lipidflow.__file__).resolve().parents[2] / "examples"
common = {"surface.maxh": 0.4, "time.scheme": "euler", "time.adaptive": False, "mesh.motion": "bgn", "time.dt": 0.025,
          "time.t_end": 0.5, "output.vtk_dt": 0.25, "output.plot": False}
cases = {"NSH, H0 = 0": "nsh_sym_demo.toml", "NSH, H0 = -1.77": "nsh_asym_demo.toml",
         "BE": "be_demo.toml", "LH": "lh_demo.toml"}
configs = {label: lipidflow.load_config(examples / name, overrides=common) for label, name in cases.items()}
for label, cfg in configs.items():
    m = cfg.model
    params = {k: v for k, v in m.model_dump().items() if k in ("kappa", "H0", "L", "a", "b", "c", "kappa_bar",
                                                                 "H0_hat", "varpi", "a_hat")}
    print(f"{label:16s} model {m.name}: {params}")

# %%
# Run them
# --------
workdir = Path(tempfile.mkdtemp(prefix="lipidflow-gallery-"))
runs = {}
for i, (label, cfg) in enumerate(configs.items()):
    runs[label] = lipidflow.run(cfg, out=workdir / f"{i}_{cfg.model.name}")
    s = runs[label].summary
    print(f"{label:16s} {s['status']}: {s['steps']} steps to t = {s['t']:.3g} in {s['wall_time_s']:.1f} s "
          f"({s['ndofs']} DOFs)")

# %%
# U_H(t) and the total energy
# ---------------------------
# All four start from the same surface, so from the same :math:`U_H`. The total energy :math:`\mathfrak{E}` is
# each model's own potential energy plus the kinetic energy (NSH: :math:`\int \frac{\kappa}{2}(H - H_0)^2`;
# BE: the elastic and thermotropic energies of β; LH: the Landau–Helfrich energy), with different zeros, so
# the right panel shows its change since t = 0.
fig, ax = plt.subplots(1, 2, figsize=(11, 4))
for label, run in runs.items():
    e = run.energy
    pos = e["t"] > 0
    ax[0].loglog(e["t"][pos], e["U_H"][pos], label=label)
    ax[1].plot(e["t"], e["E_total"] - e["E_total"].iloc[0], label=label)
ax[0].set(xlabel="t", ylabel=r"$U_H$", title=r"Helfrich energy $U_H$")
ax[1].set(xlabel="t", ylabel=r"$\mathfrak{E}(t) - \mathfrak{E}(0)$", title="total energy, change")
ax[0].set_xticks([0.03, 0.1, 0.3], labels=["0.03", "0.1", "0.3"])   # plain labels on the log axes
ax[0].set_yticks([6, 8, 10, 15, 20], labels=["6", "8", "10", "15", "20"])
ax[0].xaxis.set_minor_formatter(NullFormatter())
ax[0].yaxis.set_minor_formatter(NullFormatter())
for a in ax:
    a.grid(True, which="both", alpha=0.3)
    a.legend()
fig.tight_layout()
plt.show()

# %%
# Final values
# ------------
# ``run.summary`` is summary.json as a dict; the order models also report the range of β.
rows = []
for label, run in runs.items():
    e, s = run.energy, run.summary
    rows.append({"model": label, "U_H(0)": e["U_H"].iloc[0], "U_H": s["U_H"], "E_pot(0)": e["E_pot"].iloc[0],
                 "E_pot": e["E_pot"].iloc[-1], "E_total": s["E_total"], "beta_min": s.get("beta_min"),
                 "beta_max": s.get("beta_max"), "v": s["reduced_volume"], "wall_s": s["wall_time_s"]})
table = pd.DataFrame(rows).set_index("model")
print(f"at t = {configs['BE'].time.t_end} (U_H, E_pot, E_total, beta, v: final values):")
print(table.to_string(float_format=lambda x: f"{x:.4g}"))

# %%
# What differs
# ------------
# NSH has no order parameter: its potential energy ``E_pot`` is the Helfrich energy
# :math:`\int \frac{\kappa}{2}(H - H_0)^2`, and H0 enters it and the bending stress
# :math:`\sigma_H = -\kappa(H - H_0)\,\mathrm{II}`, not :math:`U_H` (hence the equal ``U_H(0)`` and the
# different ``E_pot(0)``).
# BE and LH carry the scalar order β (2/3: fully ordered), advanced by a molecular equation in which the
# curvature acts on β (BE: :math:`(M + \upsilon\xi^2/2)\dot\beta = L(\Delta\beta - 3\beta(H^2 - 2K)) - (2a + b\beta +
# 3c\beta^2)\beta`), and their stresses depend on β. LH, the model for asymmetric bilayers, has the bending
# modulus κ with a spontaneous curvature H0 at the ordered state β = 2/3 (Ĥ0 at the isotropic state β = 0), a
# Gaussian modulus κ̄ and a double-well potential for β (depth ϖ). The columns ``beta_min`` and ``beta_max``
# above show how far β moved from 2/3 in this short run.
