"""
A parameter sweep
=================

``lipidflow sweep SWEEP.toml`` runs the Cartesian product of the values listed in a sweep file, one
``lipidflow run`` per combination, on ``dask.distributed``, and keeps a table ``sweep.csv`` of the runs. Here
the same machinery is driven from Python for three values of the bending rigidity κ, then the runs are
overlaid with ``lipidflow plot`` and summarised with pandas.
"""

# %%
# The base config and the sweep file
# ----------------------------------
# A sweep file names a base config (relative to the sweep file) and lists values under quoted dotted keys.
# The base is ``examples/nsh_sym_demo.toml`` made small (coarse mesh, backward Euler with a fixed step, t = 0.4),
# written as a config file of its own with ``dump_config``, so that the sweep varies only κ and the run folders
# are named after it.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import lipidflow
from lipidflow.config import dump_config

examples = Path(lipidflow.__file__).resolve().parents[2] / "examples"
base = lipidflow.load_config(examples / "nsh_sym_demo.toml", overrides={
    "surface.maxh": 0.4, "time.scheme": "euler", "time.adaptive": False, "mesh.motion": "bgn", "time.dt": 0.02, "time.t_end": 0.4,
    "output.vtk_dt": 0.2})
workdir = Path(tempfile.mkdtemp(prefix="lipidflow-gallery-"))
(workdir / "base.toml").write_text(dump_config(base))
(workdir / "sweep.toml").write_text('base = "base.toml"\n\n[sweep]\n"model.kappa" = [0.1, 0.2, 0.4]\n')
print((workdir / "sweep.toml").read_text())

# %%
# ``load_sweep`` validates every combination before anything runs (a bad key or value raises
# ``lipidflow.ConfigError``) and names each run's folder after its parameters.
from lipidflow.sweep import RESOURCE, load_sweep, run_sweep

spec = load_sweep(workdir / "sweep.toml")
for r in spec.runs:
    print(f"{r.name:20s} --set {' --set '.join(r.overrides)}")

# %%
# Run the sweep
# -------------
# ``run_sweep`` starts a ``LocalCluster`` of worker processes fitted to the machine unless it is given the
# address of a scheduler. Its tasks only start ``python -m lipidflow run ...`` subprocesses, so an in-process
# cluster with one worker thread is enough here: it starts at once and, unlike worker processes started with
# the ``spawn`` method, does not re-import this script (which has no ``if __name__ == "__main__":`` guard).
# A worker with the resource ``lipidflow_run = 1`` runs one simulation at a time (``run_sweep`` then asks for
# that resource per task); with one worker the runs execute one after the other, in an order dask chooses.
# ``run_sweep`` returns the exit code of ``lipidflow sweep`` (0: all runs finished).
import logging

from distributed import LocalCluster

with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, resources={RESOURCE: 1},
                  dashboard_address=None, silence_logs=logging.ERROR) as cluster:
    code = run_sweep(spec, workdir / "sweep", scheduler=cluster.scheduler_address, progress=False,
                     echo=lambda line: print(line.replace(str(workdir), "<workdir>")))
print("exit code", code)

# %%
# The sweep folder holds one run folder per combination, ``logs/<run>.log`` (each attempt's command and output),
# ``sweep.json`` (what identifies the sweep: running it again into the same folder resumes it, skipping the
# finished runs) and ``sweep.csv``: the parameters, the status and the summary values of every run.
out = workdir / "sweep"
print(sorted(p.name for p in out.iterdir()))
table = pd.read_csv(out / "sweep.csv")
print(table[["model.kappa", "run_dir", "status", "steps", "wall_time_s", "U_H", "E_total", "area",
             "reduced_volume", "radius_equivalent"]].to_string(index=False, float_format=lambda x: f"{x:.4g}"))

# %%
# Overlay with ``lipidflow plot``
# -------------------------------
# ``lipidflow plot RUN... --y COLUMN --out FIG`` overlays energy.csv columns of several runs against t. The
# command line is a Typer app, so it can be called in-process with ``typer.testing.CliRunner`` (or as
# ``lipidflow plot`` in a shell); it writes the figure file, which we show.
from typer.testing import CliRunner

from lipidflow.cli import app

run_dirs = [str(out / name) for name in table["run_dir"]]
png = workdir / "sweep_U_H.png"
res = CliRunner().invoke(app, ["plot", *run_dirs, "--y", "U_H", "--y", "E_total", "--logx", "--out", str(png)])
print(res.output.replace(str(workdir), "<workdir>"), "exit code", res.exit_code)

fig, ax = plt.subplots(figsize=(6.4, 6.4))
ax.imshow(plt.imread(png))
ax.set_axis_off()
plt.show()

# %%
# ``lipidflow info RUN`` prints a run's status, the config's differences from the defaults and its final values.
res = CliRunner().invoke(app, ["info", run_dirs[0]])
print(res.output.replace(str(workdir), "<workdir>"))

# %%
# The same runs with pandas
# -------------------------
# Every run folder opens with ``lipidflow.open_run``. A sphere has :math:`U_H = 8\pi\kappa` whatever its
# radius, so the reduced bending energy :math:`e = U_H/(8\pi\kappa)` puts the three runs on one scale: they
# start at the same e (the initial surface is the same), and e = 1 is the sphere. The stiffer membranes get
# there sooner; with inertia (ρ = 1) e need not decrease monotonically, while the total energy in the figure
# above does.
fig, ax = plt.subplots(figsize=(6.4, 3.6))
for kappa, name in zip(table["model.kappa"], table["run_dir"]):
    e = lipidflow.open_run(out / name).energy
    ax.plot(e["t"], e["U_H"] / (8 * np.pi * kappa), label=f"κ = {kappa:g}")
ax.axhline(1.0, color="k", lw=0.8, ls=":")
ax.set(xlabel="t", ylabel=r"$e = U_H/(8\pi\kappa)$")
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
plt.show()

table["e_final"] = table["U_H"] / (8 * np.pi * table["model.kappa"])
print(table[["model.kappa", "e_final"]].to_string(index=False, float_format=lambda x: f"{x:.4f}"))
