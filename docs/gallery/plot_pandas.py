"""
Results in pandas
=================

A run folder is read with :func:`lipidflow.open_run`: ``energy`` and ``timings`` are pandas DataFrames of
``energy.csv`` and ``timings.csv``, ``summary`` is ``summary.json`` as a dict and ``config`` the config the run
used. We run four short relaxations of the perturbed sphere (two bending rigidities κ, with inertia ρ = 1 and
in the Stokes limit ρ = 0), then fit a decay rate of :math:`U_H`, look at the cost per step, and compare the
runs with a ``groupby``.
"""

# %%
# Four runs
# ---------
# ``examples/nsh_sym_demo.toml`` on a coarse mesh with backward Euler and a fixed step τ = 0.02, to t = 0.6,
# for κ ∈ {0.1, 0.2} and ρ ∈ {0, 1}.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import lipidflow

examples = Path(lipidflow.__file__).resolve().parents[2] / "examples"
common = {"surface.maxh": 0.4, "time.scheme": "euler", "time.adaptive": False, "mesh.motion": "bgn", "time.dt": 0.02,
          "time.t_end": 0.6, "output.vtk_dt": 0.3, "output.plot": False}
workdir = Path(tempfile.mkdtemp(prefix="lipidflow-gallery-"))
for kappa in (0.1, 0.2):
    for rho in (0.0, 1.0):
        cfg = lipidflow.load_config(examples / "nsh_sym_demo.toml",
                                    overrides={**common, "model.kappa": kappa, "model.rho": rho})
        lipidflow.run(cfg, out=workdir / f"kappa={kappa}_rho={rho}")
print(sorted(p.name for p in workdir.iterdir()))

# %%
# One run: energy, summary, config
# --------------------------------
run = lipidflow.open_run(workdir / "kappa=0.2_rho=0.0")
print(repr(run).replace(str(workdir), "<workdir>"))
e = run.energy
print(e[["step", "t", "dt", "U_H", "E_kin", "E_total", "dissipation", "area_drift"]].head(4).to_string(index=False))
print({k: (round(v, 6) if isinstance(v, float) else v) for k, v in run.summary.items()
       if k in ("status", "steps", "t", "U_H", "area_drift", "radius_equivalent", "wall_time_s")})
print("kappa =", run.config.model.kappa, " rho =", run.config.model.rho, " dt =", run.config.time.dt)

# %%
# Decay rate of U_H − U_H(∞)
# --------------------------
# The surface relaxes to a sphere, for which :math:`U_H(\infty) = 8\pi\kappa`. In the Stokes limit (ρ = 0,
# no kinetic energy) :math:`U_H` decreases monotonically, and the normalised excess
# :math:`y = (U_H - 8\pi\kappa)/(U_H(0) - 8\pi\kappa)` is close to a straight line on a log scale while it
# falls from about 0.3 to 0.003 (before, it falls faster; after, more slowly). A least-squares line through
# :math:`\log y` on that window gives the rate λ in :math:`y \approx C e^{-\lambda t}`.


def decay_rate(e, kappa, window=(0.003, 0.3)):
    """(rate, log C, mask of the fitted rows) of U_H - 8 pi kappa."""
    y = (e["U_H"] - 8 * np.pi * kappa) / (e["U_H"].iloc[0] - 8 * np.pi * kappa)
    fit = (y > window[0]) & (y < window[1])
    slope, logc = np.polyfit(e["t"][fit], np.log(y[fit]), 1)
    return -slope, logc, fit


kappa = run.config.model.kappa
lam, logc, fit = decay_rate(e, kappa)
y = (e["U_H"] - 8 * np.pi * kappa) / (e["U_H"].iloc[0] - 8 * np.pi * kappa)
print(f"fitted on {fit.sum()} rows, t in [{e['t'][fit].min():.2f}, {e['t'][fit].max():.2f}]: "
      f"lambda = {lam:.2f}, lambda/kappa = {lam / kappa:.1f}")

fig, ax = plt.subplots(figsize=(6.4, 3.8))
ax.semilogy(e["t"], y.where(y > 0), "o-", ms=3, label=r"$y = (U_H - 8\pi\kappa)/(U_H(0) - 8\pi\kappa)$")
ax.semilogy(e["t"][fit], np.exp(logc - lam * e["t"][fit]), "k--", label=rf"fit: $\lambda$ = {lam:.1f}")
ax.axhspan(0.003, 0.3, color="0.9", zorder=0, label="fit window")
ax.set(xlabel="t", title=r"$\kappa$ = 0.2, $\rho$ = 0 (Stokes limit)")
ax.legend()
fig.tight_layout()
plt.show()

# %%
# Time per step
# -------------
# ``timings.csv`` has one row per step: the wall time of assembly, symbolic analysis, factorisation, solve and
# sub-steps (β, none for NSH) within the step (``t_step``), the diagnostics after it, the number of GMRES
# preconditioner applications and whether the matrix was factorised in that step (``solver.strategy =
# "reuse"``: the last factorisation preconditions GMRES until refactorising pays). Wall times vary from run to
# run and machine to machine.
tm = run.timings
parts = ["t_assembly", "t_analysis", "t_factorization", "t_solve", "t_substeps", "t_diagnostics"]
print(f"{len(tm)} steps, mean t_step = {tm['t_step'].mean() * 1e3:.1f} ms")
print(tm.groupby("factorized")[["t_step", "t_factorization", "krylov_iterations"]].mean()
      .rename(index={0: "reused factorisation", 1: "factorised"}).to_string(float_format=lambda x: f"{x:.4f}"))

fig, ax = plt.subplots(figsize=(6.4, 3.6))
bottom = np.zeros(len(tm))
for c in parts:
    ax.bar(tm["step"], tm[c] * 1e3, bottom=bottom, label=c.removeprefix("t_"))
    bottom += tm[c].to_numpy() * 1e3
ax.set(xlabel="step", ylabel="wall time (ms)", title="cost of each step")
ax.legend(fontsize=8, ncol=2)
fig.tight_layout()
plt.show()

# %%
# Many runs: a table of summaries and a groupby
# ---------------------------------------------
# One row per run folder: parameters from ``run.config``, values from ``run.summary`` and the fitted rate.
rows = []
for path in sorted(workdir.iterdir()):
    r = lipidflow.open_run(path)
    lam_r, _, fit_r = decay_rate(r.energy, r.config.model.kappa)
    rows.append({"kappa": r.config.model.kappa, "rho": r.config.model.rho, "steps": r.summary["steps"],
                 "U_H": r.summary["U_H"], "e_final": r.summary["U_H"] / (8 * np.pi * r.config.model.kappa),
                 "lambda": lam_r, "fit_rows": int(fit_r.sum()),
                 "ms_per_step": 1e3 * r.timings["t_step"].mean()})
runs = pd.DataFrame(rows)
runs["lambda_over_kappa"] = runs["lambda"] / runs["kappa"]
print(runs.to_string(index=False, float_format=lambda x: f"{x:.4g}"))

# %%
# Grouped by ρ: in the Stokes limit λ/κ is nearly the same for both κ, so the rate scales with κ; with inertia
# :math:`U_H` oscillates (and the straight-line fit is rough), and λ/κ changes with κ.
print(runs.groupby("rho")[["lambda_over_kappa", "e_final", "ms_per_step"]].agg(["mean", "min", "max"])
      .to_string(float_format=lambda x: f"{x:.3g}"))

fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
for (rho, kap), grp in runs.groupby(["rho", "kappa"]):
    r = lipidflow.open_run(workdir / f"kappa={kap}_rho={rho}")
    ax[0].plot(r.energy["t"], r.energy["U_H"] / (8 * np.pi * kap), ls="-" if rho == 0 else "--",
               label=rf"$\kappa$ = {kap}, $\rho$ = {rho:g}")
for rho, grp in runs.groupby("rho"):
    ax[1].plot(grp["kappa"], grp["lambda"], "o-", label=rf"$\rho$ = {rho:g}")
ax[0].set(xlabel="t", ylabel=r"$U_H/(8\pi\kappa)$", title="reduced bending energy")
ax[1].set(xlabel=r"$\kappa$", ylabel=r"fitted $\lambda$", title="decay rate")
for a in ax:
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
fig.tight_layout()
plt.show()
