"""
Checkpoints and restarts
========================

Every run folder holds ``checkpoint.npz``, written every ``output.checkpoint_every`` steps and when the run
ends (also on Ctrl-C or SIGTERM). ``lipidflow.run(cfg, out, resume=True)`` (``lipidflow run --resume``)
continues from it, appending to ``energy.csv``, ``timings.csv`` and the ParaView series. ``time.t_end``,
``time.max_steps`` and ``[output]`` may differ from the config the checkpoint was written with; any other
difference is refused. Here we extend a finished run and compare it with a run that never stopped.
"""

# %%
# Run to t1, then resume to t2
# ----------------------------
# The perturbed sphere of ``examples/nsh_sym_demo.toml`` on a coarse mesh, with the paper's backward Euler
# scheme and a fixed step τ = 0.02: first to t1 = 0.2, then the same folder resumed with ``time.t_end = 0.4``;
# and, for comparison, a second folder run straight to t2 = 0.4.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import lipidflow

examples = Path(lipidflow.__file__).resolve().parents[2] / "examples"
euler = {"surface.maxh": 0.4, "time.scheme": "euler", "time.adaptive": False, "mesh.motion": "bgn", "time.dt": 0.02,
         "output.vtk_dt": 0.1, "output.plot": False}


def config(extra):
    return lipidflow.load_config(examples / "nsh_sym_demo.toml", overrides={**euler, **extra})


workdir = Path(tempfile.mkdtemp(prefix="lipidflow-gallery-"))
part = lipidflow.run(config({"time.t_end": 0.2}), out=workdir / "part")
print("first part:", part.summary["status"], part.summary["steps"], "steps to t =", round(part.summary["t"], 6))
part = lipidflow.run(config({"time.t_end": 0.4}), out=workdir / "part", resume=True)
print("resumed:   ", part.summary["status"], part.summary["steps"], "steps to t =", round(part.summary["t"], 6))
ref = lipidflow.run(config({"time.t_end": 0.4}), out=workdir / "ref")
print("reference: ", ref.summary["status"], ref.summary["steps"], "steps to t =", round(ref.summary["t"], 6))

# %%
# Compare
# -------
# The resumed ``energy.csv`` has the same rows as the reference, and every number in them is the same.
# ``timings.csv`` (wall times) naturally differs; the checkpoints hold the same state.
from lipidflow.io.checkpoint import load_checkpoint

a, b = part.energy, ref.energy
print(f"rows: {len(a)} resumed, {len(b)} reference; same columns: {list(a.columns) == list(b.columns)}")
print(f"max |difference| over all energy.csv columns: {(a - b).abs().max().max():.3g}")
print(f"energy.csv byte-identical: {(part.path / 'energy.csv').read_bytes() == (ref.path / 'energy.csv').read_bytes()}")
(state_a, meta_a), (state_b, meta_b) = load_checkpoint(part.path), load_checkpoint(ref.path)
print(f"final checkpoints: step {meta_a['step']} and {meta_b['step']}, "
      f"arrays equal: {all(np.array_equal(state_a[k], state_b[k]) for k in state_b)}")

fig, ax = plt.subplots(figsize=(6.4, 3.8))
ax.plot(b["t"], b["U_H"], "-", lw=3, alpha=0.4, label="uninterrupted to t2")
ax.plot(a["t"], a["U_H"], "o", ms=3.5, label="to t1, then resumed")
ax.axvline(0.2, color="k", lw=0.8, ls=":")
ax.text(0.205, a["U_H"].max(), "t1 (resumed here)", va="top", fontsize=9)
ax.set(xlabel="t", ylabel=r"$U_H$", title=r"$U_H(t)$, backward Euler, $\tau$ = 0.02")
ax.legend()
fig.tight_layout()
plt.show()

# %%
# A changed model parameter is refused (nothing is written):
try:
    lipidflow.run(config({"time.t_end": 0.6, "model.kappa": 0.3}), out=workdir / "part", resume=True)
except lipidflow.ConfigError as exc:
    print("ConfigError:", str(exc).replace(str(workdir), "<workdir>"))

# %%
# With step-size control
# ----------------------
# The demo configs use adaptive BDF2 (``time.adaptive = true``). Its controller adjusts the last steps so that
# a run ends exactly at ``t_end``; extending a *finished* run therefore continues from steps that the
# uninterrupted run did not take, and the two trajectories differ slightly (the numbers below). A stop that
# does not steer τ — ``time.max_steps`` here; an interruption by Ctrl-C, SIGTERM or ``sim.request_stop`` also
# stops between two steps — resumes to exactly the uninterrupted run. The config's scheme, with a looser
# tolerance than its ``time.tol = 1e-3`` to stay quick:
adaptive = {"surface.maxh": 0.4, "time.tol": 3e-3, "output.vtk_dt": 0.1, "output.plot": False}


def adaptive_config(extra):
    return lipidflow.load_config(examples / "nsh_sym_demo.toml", overrides={**adaptive, **extra})


ref_a = lipidflow.run(adaptive_config({"time.t_end": 0.15}), out=workdir / "adaptive_ref")
stopped = lipidflow.run(adaptive_config({"time.t_end": 0.15, "time.max_steps": 15}),
                        out=workdir / "adaptive_stopped")
print(f"stopped by max_steps at step {stopped.summary['steps']}, t = {stopped.summary['t']:.4f}")
stopped = lipidflow.run(adaptive_config({"time.t_end": 0.15}), out=workdir / "adaptive_stopped", resume=True)
extended = lipidflow.run(adaptive_config({"time.t_end": 0.1}), out=workdir / "adaptive_extended")
extended = lipidflow.run(adaptive_config({"time.t_end": 0.15}), out=workdir / "adaptive_extended", resume=True)

r = ref_a.energy
for name, run in (("stopped by max_steps, resumed", stopped), ("finished at t = 0.1, extended", extended)):
    e = run.energy
    same = len(e) == len(r) and (e["t"] == r["t"]).all()
    diff = f"{(e - r).abs().max().max():.3g}" if same else "not comparable row by row"
    print(f"{name}: {len(e) - 1} steps (reference {len(r) - 1}); same step times: {same}; "
          f"max |difference|: {diff}; final U_H {e['U_H'].iloc[-1]:.6f} (reference {r['U_H'].iloc[-1]:.6f})")

# %%
# The step sizes show where the extended run left the reference: before t = 0.1 its steps stop growing and
# become equal, the controller spreading the remaining time evenly to land on t = 0.1.
fig, ax = plt.subplots(figsize=(6.4, 3.8))
ax.plot(r["t"][1:], r["dt"][1:], "-", lw=3, alpha=0.4, label="uninterrupted")
ax.plot(stopped.energy["t"][1:], stopped.energy["dt"][1:], "o", ms=3, label="stopped by max_steps, resumed")
ax.plot(extended.energy["t"][1:], extended.energy["dt"][1:], "x", ms=4, label="finished at t = 0.1, extended")
ax.axvline(0.1, color="k", lw=0.8, ls=":")
ax.set(xlabel="t", ylabel=r"step $\tau$", title="adaptive BDF2: the steps taken")
ax.legend()
fig.tight_layout()
plt.show()
