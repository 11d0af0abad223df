"""One ParaView frame: lipidflow's quadratic cells on shared nodes (io/vtk.py) vs NGSolve's VTKOutput with
subdivision 1 (the writer before issue 13), on the same surface and fields, in one run.

Prints per writer: median and best wall time of N writes, points, cells, file size, and the area of what was
written against the surface's area (quadratic cells: degree-4 Duffy–Gauss rule with the P2 shape functions; the
old output: its flat sub-cells). Then the ratios new/old.

    .venv/bin/python benchmarks/vtk_output.py [--maxh 0.1] [--repeat 25]
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import meshio
import ngsolve as ngs
import numpy as np

from lipidflow.geometry.surfaces import Perturbation, sphere
from lipidflow.io.vtk import VTKSeries


def _flat_area(points, cells) -> float:
    total = 0.0
    for block in cells:
        tri = block.data if block.type == "triangle" else (
            np.vstack([block.data[:, [0, 1, 2]], block.data[:, [0, 2, 3]]]) if block.type == "quad" else None)
        if tri is None:
            continue
        P = points[tri]
        total += 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum()
    return float(total)


def _quadratic_area(points, cells, n=8) -> float:
    g, w = np.polynomial.legendre.leggauss(n)
    g, w = (g + 1) / 2, w / 2
    u, v = np.meshgrid(g, g, indexing="ij")
    r, s = u.ravel(), (v * (1 - u)).ravel()
    wt = np.outer(w, w).ravel() * (1 - u.ravel())
    L0 = 1 - r - s
    dNr = np.stack([-(4 * L0 - 1), 4 * r - 1, 0 * r, 4 * (L0 - r), 4 * s, -4 * s], axis=1)
    dNs = np.stack([-(4 * L0 - 1), 0 * r, 4 * s - 1, -4 * r, 4 * r, 4 * (L0 - s)], axis=1)
    P = points[cells[0].data]
    Xr, Xs = np.einsum("qa,mai->mqi", dNr, P), np.einsum("qa,mai->mqi", dNs, P)
    return float((np.linalg.norm(np.cross(Xr, Xs), axis=2) * wt).sum())


def _time(write, repeat):
    times = []
    for k in range(repeat):
        t0 = time.perf_counter()
        write(k)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maxh", type=float, default=0.1)
    ap.add_argument("--repeat", type=int, default=25)
    a = ap.parse_args()
    surf = sphere(1.0, a.maxh, [Perturbation(5, 3, 0.5)])
    mesh = surf.mesh
    V = ngs.GridFunction(ngs.VectorH1(mesh, order=2))
    V.Set(ngs.CF((ngs.y, -ngs.x, ngs.z * ngs.x)), definedon=mesh.Boundaries(".*"))
    H = ngs.GridFunction(ngs.H1(mesh, order=2))
    H.Set(ngs.x * ngs.y, definedon=mesh.Boundaries(".*"))
    p = ngs.GridFunction(ngs.H1(mesh, order=1))
    p.Set(ngs.z, definedon=mesh.Boundaries(".*"))
    fields = {"V": V, "p": p, "H": H}
    area = ngs.Integrate(1, mesh, definedon=mesh.Boundaries(".*"))
    tmp = Path(tempfile.mkdtemp())
    series = VTKSeries(mesh, fields, tmp / "new")
    new_t = _time(lambda k: series.write(float(k), k), a.repeat)
    new_file = tmp / "new" / f"fields_{0:07d}.vtu"
    m_new = meshio.read(new_file)

    def old(k):
        ngs.VTKOutput(mesh, coefs=list(fields.values()), names=list(fields), filename=str(tmp / f"old_{k}"),
                      subdivision=1).Do(vb=ngs.BND)

    old_t = _time(old, a.repeat)
    old_file = tmp / "old_0.vtu"
    m_old = meshio.read(old_file)
    print(f"unit sphere r = 1 + 0.5 Y_5^3, maxh {a.maxh}: {mesh.GetNE(ngs.BND)} elements, area {area:.6f}; "
          f"{a.repeat} writes each")
    rows = {"old (NGSolve, subdivision 1)": (old_t, m_old, old_file, _flat_area(m_old.points, m_old.cells)),
            "new (quadratic, shared nodes)": (new_t, m_new, new_file, _quadratic_area(m_new.points, m_new.cells))}
    for name, ((med, best), m, f, A) in rows.items():
        print(f"  {name:32s} median {med * 1e3:6.1f} ms, best {best * 1e3:6.1f} ms, {len(m.points):6d} points, "
              f"{sum(len(c.data) for c in m.cells):6d} cells, {f.stat().st_size / 1e6:.2f} MB, "
              f"area error {A / area - 1:+.2e}")
    print(f"  ratio new/old: time (median) {new_t[0] / old_t[0]:.2f}, file size "
          f"{new_file.stat().st_size / old_file.stat().st_size:.2f}")


if __name__ == "__main__":
    main()
