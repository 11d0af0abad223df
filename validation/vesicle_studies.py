"""Vesicle and Lo/Ld studies: run the examples vesicle_*.toml and lold_*.toml and make one figure per study.

Studies (examples/<name>.toml):
  vesicle_prolate      NSH, prolate v = 0.8, conserved volume -> prolate equilibrium (e_ref = 1.3874)
  vesicle_deflation    NSH, oblate v = 0.9 deflated to v = 0.6 over T = 5 -> discocyte (e_ref = 1.9557)
  lold_be_coarsening   BE set (a), unit sphere, conserved volume, noisy beta0: domain coarsening
  lold_lh_coarsening   LH set (b), same
  lold_lh_budding      LH set (c), prolate v = 0.9, conserved volume, two Lo caps in Ld: budding?

Each study is run with the CLI (``lipidflow run CONFIG --out RUNS/<name>``; a run whose summary.json says
"finished" is reused unless --force), with OMP_NUM_THREADS=1, one at a time. Then
``validation/vesicle_studies_<name>.png`` shows the surface at four times coloured by H (NSH) or beta (BE/LH),
rendered from the run's ParaView frames (the P1 sub-triangles of the VTK output, matplotlib Poly3DCollection),
and the curves of U_H / E_total, |volume_drift|, reduced volume, pressure jump, min angle and, for Lo/Ld, the
contour length and the Lo/Ld domain counts. The key numbers are printed and written to RUNS/numbers.json.

Run:  .venv/bin/python validation/vesicle_studies.py [--studies a,b] [--runs DIR] [--force] [--no-run]
      [--set KEY=VALUE ...]   (--set is passed to every run, e.g. --set surface.maxh=0.3 for a quick look)
Default RUNS = validation/vesicle_studies_runs/ (it holds a .gitignore: never committed).
validation/vesicle_studies.md discusses the results.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

STUDIES = {
    "vesicle_prolate": dict(kind="nsh", colour="H", ref=("prolate", 0.8), times=(0.0, 1.0, 2.0, "end")),
    "vesicle_deflation": dict(kind="nsh", colour="H", ref=("oblate", 0.6), times=(0.0, 2.0, 5.0, "end")),
    "lold_be_coarsening": dict(kind="lold", colour="beta", times=(0.0, 0.25, 1.0, "end")),
    "lold_lh_coarsening": dict(kind="lold", colour="beta", times=(0.0, 0.25, 1.0, "end")),
    "lold_lh_budding": dict(kind="lold", colour="beta", times=(0.0, 0.2, 0.5, "end")),
}
KAPPA_NSH = 0.2


# ----------------------------------------------------------------------------------------------- running
def lipidflow_exe() -> str:
    exe = Path(sys.executable).with_name("lipidflow")
    return str(exe) if exe.exists() else str(ROOT / ".venv" / "bin" / "lipidflow")


def status(out: Path) -> str | None:
    try:
        return json.loads((out / "summary.json").read_text()).get("status")
    except (OSError, ValueError):
        return None


def run_study(name: str, runs: Path, force: bool, sets: list[str]) -> dict:
    """Run examples/<name>.toml into runs/<name> (skipped if finished, unless force); returns the summary."""
    out = runs / name
    if not force and status(out) == "finished":
        print(f"[{name}] finished run found in {out}: reused", flush=True)
    else:
        cmd = [lipidflow_exe(), "run", str(ROOT / "examples" / f"{name}.toml"), "--out", str(out), "--force",
               "--quiet"]
        for s in sets:
            cmd += ["--set", s]
        print(f"[{name}] {' '.join(cmd)}", flush=True)
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=env, cwd=ROOT)
        print(f"[{name}] exit {proc.returncode} after {time.perf_counter() - t0:.0f} s", flush=True)
    return json.loads((out / "summary.json").read_text())


def ensure_runs_folder(runs: Path) -> None:
    runs.mkdir(parents=True, exist_ok=True)
    gi = runs / ".gitignore"
    if not gi.exists():
        gi.write_text("# run outputs of validation/vesicle_studies.py: never committed\n*\n")


# ----------------------------------------------------------------------------------------------- VTK frames
def frames(run: Path) -> list[tuple[float, Path]]:
    """(t, path) of the ParaView series, in time order."""
    pvd = run / "paraview" / "fields.pvd"
    root = ET.parse(pvd).getroot()
    out = [(float(d.get("timestep")), run / "paraview" / d.get("file")) for d in root.iter("DataSet")]
    return sorted(out)


def read_frame(path: Path) -> dict:
    """Triangles (N, 3, 3) and point fields per triangle corner ((N, 3) scalars) of one VTK frame: quadratic
    triangles (lipidflow's writer) are split into their 4 sub-triangles through the edge midpoints; the linear
    triangles and quads of older frames (NGSolve's subdivided output) are read too."""
    import meshio

    m = meshio.read(path)
    tri = []
    for block in m.cells:
        c = block.data
        if block.type == "triangle":
            tri.append(c)
        elif block.type == "triangle6":  # corners 0, 1, 2, then mid(01), mid(12), mid(20)
            tri += [c[:, [0, 3, 5]], c[:, [3, 1, 4]], c[:, [5, 4, 2]], c[:, [3, 4, 5]]]
        elif block.type == "quad":
            tri += [c[:, [0, 1, 2]], c[:, [0, 2, 3]]]
    tri = np.concatenate(tri)
    out = {"tris": m.points[tri], "points": m.points}
    for k, v in m.point_data.items():
        if v.ndim == 1 or v.shape[1] == 1:
            out[k] = v.reshape(-1)[tri]
    return out


def pick_frames(fr: list[tuple[float, Path]], times) -> list[tuple[float, Path]]:
    picked = []
    for t in times:
        if t == "end":
            picked.append(fr[-1])
        else:
            picked.append(min(fr, key=lambda f: abs(f[0] - t)))
    return picked


def phase_stats(frame: dict, threshold: float) -> dict:
    """Area-weighted means (and medians, standard deviations) of H over the Lo (mean corner beta > threshold) and
    Ld sub-triangles, the Lo area fraction and the mean distance from the centroid of the Lo and Ld parts."""
    T = frame["tris"]
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    c = T.mean(axis=1)
    centroid = (c * area[:, None]).sum(axis=0) / area.sum()
    r = np.linalg.norm(c - centroid, axis=1)
    H = frame["H"].mean(axis=1)
    lo = frame["beta"].mean(axis=1) > threshold
    res = {"lo_area_fraction": float(area[lo].sum() / area.sum())}
    for key, mask in (("lo", lo), ("ld", ~lo)):
        w = area[mask]
        res[f"H_{key}"] = float((H[mask] * w).sum() / w.sum()) if w.sum() > 0 else math.nan
        res[f"H_{key}_median"] = float(np.median(H[mask])) if mask.any() else math.nan
        res[f"H_{key}_std"] = float(np.sqrt((w * (H[mask] - res[f"H_{key}"]) ** 2).sum() / w.sum())) \
            if w.sum() > 0 else math.nan
        res[f"r_{key}"] = float((r[mask] * w).sum() / w.sum()) if w.sum() > 0 else math.nan
    res["H_min"], res["H_max"] = float(frame["H"].min()), float(frame["H"].max())
    return res


def vertex_domain_counts(frame: dict, threshold: float) -> tuple[int, int]:
    """An independent count of the Lo/Ld domains of one VTK frame: connected components of the VTK vertices with
    beta above (below) the threshold, joined by the sub-triangle edges whose two ends are both above (below).
    Cruder than lipidflow.diagnostics.domains (no level-set interpolation), for a cross-check."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    T = frame["tris"]
    _, vid = np.unique(np.round(T.reshape(-1, 3), 7), axis=0, return_inverse=True)
    vid = vid.reshape(-1, 3)
    nv = int(vid.max()) + 1
    bv = np.zeros(nv)
    bv[vid.ravel()] = frame["beta"].ravel()
    edges = np.concatenate([vid[:, [0, 1]], vid[:, [1, 2]], vid[:, [2, 0]]])
    out = []
    for mask in (bv > threshold, bv < threshold):
        e = edges[mask[edges[:, 0]] & mask[edges[:, 1]]]
        g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(nv, nv))
        _, lab = connected_components(g, directed=False)
        out.append(int(np.unique(lab[mask]).size))
    return out[0], out[1]


# ----------------------------------------------------------------------------------------------- drawing
def _view(elev, azim):
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def draw_surface(ax, tris, values, cmap, norm, elev=20.0, azim=-60.0, extent=1.6):
    """Poly3DCollection of the front faces, coloured by their mean corner value, Lambert-shaded (the shading
    of lipidflow.paper.render.render_surface, with any colour map)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    c = tris.mean(axis=1)
    tris = tris - c.mean(axis=0)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    if np.sum(np.einsum("ij,ij->i", n, tris.mean(axis=1))) < 0:
        n = -n
    view = _view(elev, azim)
    front = n @ view > -0.05
    light = _view(elev + 30.0, azim - 35.0)
    shade = 0.5 + 0.5 * np.clip(n @ light, 0.0, 1.0)
    rgb = cmap(norm(values.mean(axis=1)))[:, :3] * shade[:, None]
    col = np.clip(rgb, 0, 1)[front]
    ax.add_collection3d(Poly3DCollection(tris[front], facecolors=col, edgecolors=col, linewidths=0.3))
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-extent, extent)
    ax.set_box_aspect((1, 1, 1), zoom=1.25)
    ax.set_proj_type("ortho")
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()


def figure(name: str, spec: dict, run: Path, numbers: dict, png: Path) -> None:
    import pandas as pd
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LinearSegmentedColormap, Normalize
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter
    import matplotlib
    from matplotlib import cm

    E = pd.read_csv(run / "energy.csv")
    fr = pick_frames(frames(run), spec["times"])
    data = [read_frame(p) for _, p in fr]
    field = spec["colour"]
    if field == "H":
        lo = min(float(d["H"].min()) for d in data)
        hi = max(float(d["H"].max()) for d in data)
        cmap, norm, label = matplotlib.colormaps["viridis_r"], Normalize(lo, hi), "H (outward normal: sphere H = −2/R)"
    else:
        thr = numbers["threshold"]
        cmap = LinearSegmentedColormap.from_list("lold", ["#2b6cb0", "#f7f7f7", "#c04a02"])
        norm, label = Normalize(0.0, 2 * thr, clip=True), f"β (Ld 0 … Lo {2 * thr:.3g}; threshold {thr:.3g})"
    lold = spec["kind"] == "lold"
    fig = Figure(figsize=(11, 9.2), dpi=72)
    FigureCanvasAgg(fig)
    nrow_c = 3
    gtop = fig.add_gridspec(1, 4, left=0.02, right=0.98, top=0.95, bottom=0.67, wspace=0.02)
    gs = fig.add_gridspec(nrow_c, 4, hspace=0.5, wspace=0.32, left=0.06, right=0.98, top=0.57, bottom=0.05)
    elev = 10.0 if name == "vesicle_prolate" else 25.0
    extent = 1.02 * max(float(np.abs(d["tris"] - d["tris"].reshape(-1, 3).mean(axis=0)).max()) for d in data)
    for i, ((t, _), d) in enumerate(zip(fr, data)):
        ax = fig.add_subplot(gtop[0, i], projection="3d")
        draw_surface(ax, d["tris"], d[field], cmap, norm, elev=elev, extent=extent)
        ax.set_title(f"t = {t:.3g}", fontsize=10)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    cax = fig.add_axes((0.3, 0.635, 0.4, 0.012))
    fig.colorbar(sm, cax=cax, orientation="horizontal").set_label(label, fontsize=8)
    cax.tick_params(labelsize=7)
    t = E["t"].to_numpy()

    def panel(r, c, title):
        ax = fig.add_subplot(gs[r, c])
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.yaxis.set_minor_formatter(NullFormatter())
        if r == nrow_c - 1:
            ax.set_xlabel("t", fontsize=8)
        return ax

    ax = panel(0, 0, "energy")
    if spec["kind"] == "nsh":
        ax.plot(t, E["U_H"] / (8 * math.pi * KAPPA_NSH), label="e = U_H/(8πκ)")
        ax.axhline(numbers["e_ref"], color="k", ls=":", lw=1, label=f"axisym. ref {numbers['e_ref']:.4f}")
        ax.set_xscale("symlog", linthresh=0.1)
        ax.set_xlim(left=0.0)
    else:
        ax.plot(t, E["E_total"], label="E_total")
        ax.plot(t, E["U_H"], label="U_H")
    ax.legend(fontsize=7)
    ax = panel(0, 1, "|volume_drift|  (V/V* − 1)")
    ax.semilogy(t[1:], np.abs(E["volume_drift"].to_numpy()[1:]) + 1e-18)
    ax = panel(0, 2, "reduced volume")
    ax.plot(t, E["reduced_volume"])
    ax.ticklabel_format(axis="y", useOffset=False)
    ax = panel(0, 3, "pressure jump Δp")
    ax.plot(t[1:], E["pressure_jump"].to_numpy()[1:])
    ax = panel(1, 0, "E_total step change ΔE (symlog)")
    dE = np.diff(E["E_total"].to_numpy())
    ax.plot(t[1:], dE, ".", ms=2)
    ax.set_yscale("symlog", linthresh=1e-6)
    lo_, hi_ = ax.get_ylim()
    ax.set_yticks([v for v in (-1e-1, -1e-3, -1e-5, 0.0, 1e-5, 1e-3, 1e-1) if lo_ <= v <= hi_])
    ax.axhline(0.0, color="k", lw=0.6)
    ax = panel(1, 1, "min angle (deg)")
    ax.plot(t, E["min_angle_deg"])
    ax = panel(1, 2, "max |V|")
    ax.semilogy(t[1:], E["max_speed"].to_numpy()[1:] + 1e-18)
    ax = panel(1, 3, "time step τ")
    ax.semilogy(t, E["dt"])
    if lold:
        ax = panel(2, 0, "contour length {β = threshold}")
        ax.plot(t, E["contour_length"])
        ax = panel(2, 1, "domains")
        ax.step(t, E["lo_domains"], where="post", label="Lo")
        ax.step(t, E["ld_domains"], where="post", label="Ld")
        if max(E["lo_domains"].max(), E["ld_domains"].max()) > 30:
            ax.set_yscale("log")
        ax.legend(fontsize=7)
        ax = panel(2, 2, "β min / mean / max; Lo fraction")
        for k in ("beta_min", "beta_mean", "beta_max", "lo_fraction"):
            ax.plot(t, E[k], label=k)
        ax.legend(fontsize=6)
        ax = panel(2, 3, "mean H over Lo / Ld (frames)")
        allf = frames(run)
        st = [phase_stats(read_frame(p), numbers["threshold"]) for _, p in allf]
        tt = [f[0] for f in allf]
        ax.plot(tt, [s["H_lo"] for s in st], "o-", ms=3, label="Lo")
        ax.plot(tt, [s["H_ld"] for s in st], "s-", ms=3, label="Ld")
        ax.legend(fontsize=7)
    else:
        from axisymmetric_reference import generating_curve

        ax = fig.add_subplot(gs[2, 0:2])
        ax.set_title("final profile: (r, z) of every VTK point vs axisymmetric reference", fontsize=9)
        P = data[-1]["points"]
        P = P - 0.5 * (P.max(axis=0) + P.min(axis=0))
        r, z = np.hypot(P[:, 0], P[:, 1]), P[:, 2]
        g = generating_curve(*spec["ref"])
        gr, gz = np.asarray(g["r"]), np.asarray(g["z"])
        fem = (np.r_[r, -r], np.r_[z, z])
        ref = (np.r_[gr, -gr[::-1]], np.r_[gz, gz[::-1]])
        if spec["ref"][0] == "prolate":   # long axis horizontal
            fem, ref = fem[::-1], ref[::-1]
        ax.plot(*fem, ".", ms=1, color="C0", label=f"FEM, t = {fr[-1][0]:.3g}")
        ax.plot(*ref, "k-", lw=0.8, label="reference")
        ax.set_aspect("equal")
        ax.set_xlabel("z" if spec["ref"][0] == "prolate" else "±r", fontsize=8)
        ax.set_ylabel("±r" if spec["ref"][0] == "prolate" else "z", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="center", frameon=False)
        ax = panel(2, 2, "|e − e_ref| / e_ref")
        ax.semilogy(t, np.abs(E["U_H"] / (8 * math.pi * KAPPA_NSH) / numbers["e_ref"] - 1) + 1e-18)
        ax.set_xscale("symlog", linthresh=0.1)
        ax.set_xlim(left=0.0)
        ax = panel(2, 3, "area drift A/A₀ − 1")
        ax.plot(t, E["area_drift"])
    fig.suptitle(f"{name}: examples/{name}.toml", fontsize=11, y=0.995)
    fig.savefig(png, dpi=72)


# ----------------------------------------------------------------------------------------------- numbers
def study_numbers(name: str, spec: dict, run: Path) -> dict:
    import pandas as pd

    E = pd.read_csv(run / "energy.csv")
    S = json.loads((run / "summary.json").read_text())
    cfg = (run / "config.toml").read_text()
    dE = np.diff(E["E_total"].to_numpy())
    num = {
        "status": S["status"], "wall_time_s": S["wall_time_s"], "steps": S["steps"], "t": S["t"],
        "ndofs": S["ndofs"], "rejected_steps": S.get("rejected_steps"), "dt_halvings": S.get("dt_halvings"),
        "max_abs_volume_drift": float(np.abs(E["volume_drift"]).max()),
        "max_abs_area_drift": float(np.abs(E["area_drift"]).max()),
        "max_dE_total": float(dE.max()), "n_dE_positive": int((dE > 0).sum()),
        "E_total_start": float(E["E_total"].iloc[0]), "E_total_end": float(E["E_total"].iloc[-1]),
        "min_angle_deg_min": float(E["min_angle_deg"].min()),
        "min_angle_deg_start": float(E["min_angle_deg"].iloc[0]),
        "min_angle_deg_end": float(E["min_angle_deg"].iloc[-1]),
        "reduced_volume_end": float(E["reduced_volume"].iloc[-1]),
        "pressure_jump_end": float(E["pressure_jump"].iloc[-1]),
        "pressure_jump_range_last_half": [float(E["pressure_jump"][E["t"] >= E["t"].iloc[-1] / 2].min()),
                                          float(E["pressure_jump"][E["t"] >= E["t"].iloc[-1] / 2].max())],
        "max_speed_end": float(E["max_speed"].iloc[-1]),
        "scheme": "bdf2" if 'scheme = "bdf2"' in cfg else "euler",
    }
    if spec["kind"] == "nsh":
        from axisymmetric_reference import reference

        branch, v = spec["ref"]
        e = E["U_H"].to_numpy() / (8 * math.pi * KAPPA_NSH)
        num.update(e_start=float(e[0]), e_end=float(e[-1]), e_ref=float(reference(branch, v)["e"]))
        num["e_rel_err"] = num["e_end"] / num["e_ref"] - 1
        num["e_min"] = float(e.min())
        # after the volume target stops moving, does e ever increase?
        held = E["t"].to_numpy()[:-1] >= _deflation_time(cfg)   # steps that start with the target held
        dEh = np.diff(E["E_total"].to_numpy())[held]
        num["max_dE_total_held_volume"] = float(dEh.max()) if dEh.size else math.nan
        fr = frames(run)
        num["profile"] = profile_numbers(read_frame(fr[-1][1]), branch, v)
    else:
        from lipidflow.config import load_config
        from lipidflow.diagnostics.coexistence import domain_threshold
        from lipidflow.models import get_model

        rc = load_config(run / "config.toml")
        model = get_model(rc.model.name)(rc.model.params())
        A0 = float(E["area"].iloc[0])
        (field,) = [f for f in model.fields() if f.domains is not None]
        num["threshold"] = float(domain_threshold(field, A0))
        for k in ("contour_length", "lo_domains", "ld_domains", "lo_fraction", "beta_min", "beta_max"):
            num[f"{k}_start"] = float(E[k].iloc[0])
            num[f"{k}_end"] = float(E[k].iloc[-1])
        fr = frames(run)
        f0, f1 = read_frame(fr[0][1]), read_frame(fr[-1][1])
        num["phase_start"] = phase_stats(f0, num["threshold"])
        num["phase_end"] = phase_stats(f1, num["threshold"])
        # cross-check of the lo_domains / ld_domains columns on the first and last frames
        num["vertex_graph_domains_start"] = vertex_domain_counts(f0, num["threshold"])
        num["vertex_graph_domains_end"] = vertex_domain_counts(f1, num["threshold"])
        num["domain_changes"] = [(float(a), int(b), int(c)) for a, b, c in
                                 _changes(E["t"], E["lo_domains"], E["ld_domains"])]
    return num


def _deflation_time(cfg_text: str) -> float:
    import tomllib

    c = tomllib.loads(cfg_text).get("constraints", {})
    return float(c.get("deflation_time", 0.0))


def _changes(t, lo, ld):
    out, prev = [], None
    for a, b, c in zip(t, lo, ld):
        if (b, c) != prev:
            out.append((a, b, c))
            prev = (b, c)
    return out[:40]


def profile_numbers(frame: dict, branch: str, v: float) -> dict:
    """Shape of the final frame about its axis of symmetry (the z axis of the spheroid), from the VTK points
    centred at their bounding-box centre: z-extent / diameter (prolate: length / diameter; oblate: maximal
    thickness / diameter) and the thickness on the axis / diameter, against the reference."""
    from axisymmetric_reference import reference

    P = frame["points"]
    P = P - 0.5 * (P.max(axis=0) + P.min(axis=0))   # bounding-box centre (the nodes are not uniform)
    r, z = np.hypot(P[:, 0], P[:, 1]), P[:, 2]
    D = 2 * r.max()
    near = r < 0.05 * r.max()
    ref = reference(branch, v)
    out = {"length_over_diameter" if branch == "prolate" else "max_thickness_over_diameter":
           float((z.max() - z.min()) / D),
           "axis_thickness_over_diameter": float((z[near].max() - z[near].min()) / D),
           "ref_aspect": float(ref["aspect"]),
           "ref_axis_thickness_over_diameter": float(ref["pole_thickness_over_diameter"]),
           "biconcave": bool((z[near].max() - z[near].min()) < 0.98 * (z.max() - z.min()))}
    return out


# ----------------------------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--studies", default=",".join(STUDIES))
    ap.add_argument("--runs", default=str(HERE / "vesicle_studies_runs"))
    ap.add_argument("--force", action="store_true", help="rerun finished runs")
    ap.add_argument("--no-run", action="store_true", help="only figures and numbers of existing runs")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE passed to every run")
    a = ap.parse_args(argv)
    runs = Path(a.runs)
    ensure_runs_folder(runs)
    names = [n for n in a.studies.split(",") if n]
    for n in names:
        if n not in STUDIES:
            ap.error(f"unknown study {n!r}: one of {', '.join(STUDIES)}")
    if not a.no_run:
        for n in names:
            run_study(n, runs, a.force, a.set)
    numbers_path = runs / "numbers.json"
    allnum = json.loads(numbers_path.read_text()) if numbers_path.exists() else {}
    for n in names:
        run = runs / n
        if status(run) is None:
            print(f"[{n}] no run in {run}: skipped")
            continue
        num = study_numbers(n, STUDIES[n], run)
        allnum[n] = num
        print(f"[{n}] " + json.dumps(num, indent=None, default=float), flush=True)
        if not a.no_figures:
            png = HERE / f"vesicle_studies_{n}.png"
            figure(n, STUDIES[n], run, num, png)
            print(f"[{n}] wrote {png} ({png.stat().st_size / 1024:.0f} KB)")
        numbers_path.write_text(json.dumps(allnum, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
