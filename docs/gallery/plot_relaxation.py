"""
Relaxation of a perturbed sphere
================================

The quick start's job: the unit sphere perturbed by the spherical harmonic mode l = 5, m = 3 with amplitude 0.5
relaxes under the surface Navier–Stokes–Helfrich model (NSH, H0 = 0) towards a sphere. We run
``examples/nsh_sym_demo.toml`` on a coarser mesh, with a looser step-size tolerance and to a shorter time
than the config says, look at the
Helfrich energy :math:`U_H = \\int \\frac{\\kappa}{2} H^2` and the energy balance, at the run folder, and draw
the initial and the final surface coloured by the mean curvature :math:`H`.
"""

# %%
# Load the config with overrides
# -------------------------------
# ``load_config`` takes dotted keys, as ``lipidflow run --set`` does. The config's time scheme is kept
# (adaptive BDF2, ``time.scheme = "bdf2"``, ``time.adaptive = true``); we coarsen the mesh (``maxh = 0.4``
# instead of 0.3), loosen the step-size control's tolerance (``time.tol = 3e-3`` instead of 1e-3) and stop at
# t = 1 instead of 5. The example configs are found relative to the package, which is installed in editable
# mode from the source checkout.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import lipidflow

examples = Path(lipidflow.__file__).resolve().parents[2] / "examples"
cfg = lipidflow.load_config(examples / "nsh_sym_demo.toml",
                            overrides={"surface.maxh": 0.4, "time.tol": 3e-3, "time.t_end": 1.0})
print(f"model {cfg.model.name}: kappa = {cfg.model.kappa}, H0 = {cfg.model.H0}, rho = {cfg.model.rho}; "
      f"scheme {cfg.time.scheme}, adaptive = {cfg.time.adaptive}, tol = {cfg.time.tol}, t_end = {cfg.time.t_end}")

# %%
# A callback that keeps the surface
# ---------------------------------
# ``lipidflow.run`` accepts extra ``(callback, schedule)`` pairs. A :class:`lipidflow.Callback` has hooks at
# the start and the finish of a run besides the per-step call, so with the schedule
# ``IterationInterval(0)`` (never after a step) this one samples the surface exactly twice: at t = 0 and at
# the end. ``sub_triangulation`` (from :mod:`lipidflow.diagnostics.domains`) splits every curved P2 element
# into flat triangles whose corners lie on the surface; there we evaluate the position and the mean-curvature
# field ``sim.state.H`` (a sphere of radius R has H = −2/R in the package's convention).
from lipidflow.diagnostics.domains import sub_triangulation


def sample_surface(sim):
    """(vertices (n, 3), triangles (m, 3), H at the vertices (n,)) of the current surface."""
    points, triangles, index = sub_triangulation(sim.surface, subdivision=1)
    X = np.asarray(sim.surface.position(points)).reshape(-1, 3)
    H = np.asarray(sim.state.H(points)).ravel()
    verts, h = np.zeros((index.max() + 1, 3)), np.zeros(index.max() + 1)
    verts[index], h[index] = X, H          # points shared by neighbouring elements get one vertex
    return verts, index[triangles], h


class KeepSurface(lipidflow.Callback):
    def __init__(self):
        self.surfaces = {}

    def start(self, sim):
        self.surfaces["initial"] = (sim.clock.t, *sample_surface(sim))

    def finish(self, sim, status):
        self.surfaces["final"] = (sim.clock.t, *sample_surface(sim))


keep = KeepSurface()

# %%
# Run
# ---
# The run folder must be new (or empty); ``progress=False`` (the default) prints no progress bar. The
# returned :class:`lipidflow.Run` reads the folder lazily.
workdir = Path(tempfile.mkdtemp(prefix="lipidflow-gallery-"))
run = lipidflow.run(cfg, out=workdir / "relaxation", callbacks=[(keep, lipidflow.IterationInterval(0))])
s = run.summary
print(f"{s['status']}: {s['steps']} steps ({s['rejected_steps']} rejected) to t = {s['t']:.3g}, "
      f"{s['ndofs']} DOFs, {s['wall_time_s']:.1f} s")

# %%
# The run folder
# --------------
# ``config.toml`` is the resolved config (a valid config itself), ``energy.csv`` has a row per step (the
# config's ``output.csv_every = 1``), ``timings.csv`` the cost of every step, ``summary.json`` the status and
# the final values, ``checkpoint.npz`` the state to resume from (:doc:`plot_restart`), ``energy.png`` a log–log
# plot of :math:`U_H` and the total energy, and ``paraview/fields.pvd`` the ParaView series of V, p and H on
# the deformed surface (open it in ParaView; here a frame every ``output.vtk_dt = 0.05`` of simulated time).
for p in sorted(run.path.iterdir()):
    extra = f" ({len(list(p.iterdir()))} files, fields.pvd among them)" if p.is_dir() else ""
    print(f"  {p.name}{'/' if p.is_dir() else ''}{extra}")

e = run.energy
print(f"\nenergy.csv: {len(e)} rows, columns:\n  " + ", ".join(e.columns))

# %%
# The Helfrich energy and the energy balance
# ------------------------------------------
# A sphere has :math:`U_H = 8\pi\kappa` whatever its radius, the level the relaxation approaches. With
# inertia (ρ = 1) :math:`U_H` need not decrease monotonically; the total energy
# :math:`\mathfrak{E} = E_{pot} + E_{kin}` decreases at the rate of the dissipation D (``dissipation``), so
# :math:`\mathfrak{E}(t)` should follow :math:`\mathfrak{E}(0) - \int_0^t D`. The column ``energy_residual`` is
# the discrete form of that balance, :math:`(\mathfrak{E}^{n+1} - \mathfrak{E}^n)/\tau + D^{n+1}` (the volume is
# free here, so there is no pressure work): zero for an exact energy law, negative where the discretisation
# dissipates more than D, positive where less. ``area_drift`` is :math:`A/A_0 - 1` (the surface is
# inextensible); ``reduced_volume`` is :math:`v = V/(\frac{4\pi}{3}R_A^3)`, 1 for a sphere.
from scipy.integrate import cumulative_trapezoid

UH_sphere = 8 * np.pi * cfg.model.kappa
t = e["t"].to_numpy()
E_balance = e["E_total"].iloc[0] - cumulative_trapezoid(e["dissipation"], t, initial=0.0)
fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
pos = t > 0
ax[0].loglog(t[pos], e["U_H"][pos], label=r"$U_H$")
ax[0].loglog(t[pos], e["E_total"][pos], "--", label=r"$\mathfrak{E}$ (total)")
ax[0].axhline(UH_sphere, color="k", lw=0.8, ls=":", label=r"$8\pi\kappa$")
ax[0].set(xlabel="t", ylabel="energy", title="energies")
ax[0].legend()
ax[1].plot(t, e["E_total"], label=r"$\mathfrak{E}(t)$")
ax[1].plot(t, E_balance, "--", label=r"$\mathfrak{E}(0) - \int_0^t D$")
ax[1].plot(t, e["energy_residual"], label="energy_residual")
ax[1].set(xlabel="t", title="energy balance")
ax[1].legend()
ax[2].plot(t, e["area_drift"], label=r"area drift $A/A_0-1$")
ax[2].set(xlabel="t", title="area and reduced volume")
ax2 = ax[2].twinx()
ax2.plot(t, e["reduced_volume"], color="C1", label="reduced volume v")
ax2.set_ylabel("v")
ax[2].legend(loc="upper left")
ax2.legend(loc="lower right")
fig.tight_layout()
plt.show()

dE = np.diff(e["E_total"].to_numpy())
print(f"U_H: {e['U_H'].iloc[0]:.4f} -> {e['U_H'].iloc[-1]:.4f} (8 pi kappa = {UH_sphere:.4f})")
print(f"E_total: {e['E_total'].iloc[0]:.4f} -> {e['E_total'].iloc[-1]:.4f}, E(0) - int D = {E_balance[-1]:.4f}; "
      f"largest step-to-step change {dE.max():.2e} (summary.json: max_energy_increase = "
      f"{s['max_energy_increase']:.2e})")
print(f"energy_residual: min {e['energy_residual'].min():.3g}, max {e['energy_residual'].max():.3g} "
      f"(D: max {e['dissipation'].max():.3g})")
print(f"area drift: largest |A/A0 - 1| = {e['area_drift'].abs().max():.2e}; "
      f"reduced volume {e['reduced_volume'].iloc[0]:.4f} -> {e['reduced_volume'].iloc[-1]:.4f}; "
      f"R_eq = sqrt(A/4pi) = {s['radius_equivalent']:.4f}")

# %%
# On a mesh this coarse the balance is only approximate: the two energy curves in the middle panel separate,
# and ``energy_residual`` (r = ∂_τE + D with the scheme's own difference quotient of E) takes both signs (the
# numbers above). Its first step carries the initial layer (V⁰ = 0 against the bending force). After it, r has
# a time part, O(τ²) for BDF2 and O(τ) for Euler, and a space part: with fixed τ at maxh 0.3
# (``validation/time_accuracy.py residual``, table (h)) the mean of r over t ≥ 0.05 is +1.1 … +1.3 for BDF2 at
# τ = 0.01 … 0.0025 — the same at every τ, a space error — against a peak dissipation of about 66, while the
# paper's scheme (``time.scheme = "euler"``, BGN) has −2.5, −1.5, −0.9 at τ = 0.005, 0.0025, 0.00125: numerical
# dissipation, shrinking with τ (docs/numerics.md §8).

# %%
# The surface, coloured by H
# --------------------------
# ``plot_trisurf`` with our own face colours: H (the mean of the triangle's corners) on one colour scale for
# both surfaces (clipped to the 1st–99th percentile of the values), shaded by a light from the upper left. The
# perturbed sphere has regions of both signs of H; the final surface is on its way to the sphere of the same
# area, H = −2/R_eq, and its H is spread around that value (printed below).
from matplotlib import cm
from matplotlib.colors import Normalize

h_all = np.concatenate([keep.surfaces[k][3] for k in ("initial", "final")])
norm = Normalize(*np.percentile(h_all, [1, 99]), clip=True)
cmap = plt.get_cmap("viridis")
light = np.array([-0.4, -0.5, 0.75]) / np.linalg.norm([-0.4, -0.5, 0.75])


def draw(ax, verts, tris, h):
    corners = verts[tris]                                    # (m, 3, 3)
    n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n *= np.sign(np.einsum("ij,ij->i", n, corners.mean(axis=1) - verts.mean(axis=0)))[:, None]  # outward
    shade = 0.6 + 0.4 * np.clip(n @ light, 0.0, 1.0)
    colours = cmap(norm(h[tris].mean(axis=1)))[:, :3] * shade[:, None]
    surf = ax.plot_trisurf(verts[:, 0], verts[:, 1], verts[:, 2], triangles=tris, shade=False, linewidth=0.3)
    surf.set_facecolor(colours)
    surf.set_edgecolor(colours)
    lim = 1.3
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(-lim, lim))
    ax.set_box_aspect((1, 1, 1), zoom=1.3)
    ax.view_init(elev=20, azim=-60)
    ax.set_axis_off()


fig = plt.figure(figsize=(10, 5))
for i, key in enumerate(("initial", "final")):
    t_k, verts, tris, h = keep.surfaces[key]
    ax = fig.add_subplot(1, 2, i + 1, projection="3d")
    draw(ax, verts, tris, h)
    ax.set_title(f"{key}: t = {t_k:.2g}, H in [{h.min():.2f}, {h.max():.2f}]")
fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=fig.axes, shrink=0.6, label="H")
plt.show()

_, verts, tris, h = keep.surfaces["final"]
print(f"{len(tris)} triangles; final H in [{h.min():.3f}, {h.max():.3f}], median {np.median(h):.3f}; "
      f"-2/R_eq = {-2 / s['radius_equivalent']:.3f}")
