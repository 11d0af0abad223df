"""Output files: atomic JSON/text writes, the energy CSV, the ParaView series, the energy plot."""
from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from pathlib import Path

import ngsolve as ngs

__all__ = ["atomic_write_text", "write_json", "EnergyCSV", "VTKSeries", "plot_energy"]


def atomic_write_text(path: Path, text: str) -> None:
    """Write via a temporary file in the same folder and ``os.replace`` (never a half-written file)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, data: dict) -> None:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        return v

    atomic_write_text(path, json.dumps(clean(data), indent=2) + "\n")


class EnergyCSV:
    """``energy.csv``: one row per logged step, flushed at once (a crash loses at most the current row)."""

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = Path(path), columns
        self._fh = open(self.path, "w", newline="")
        self._w = csv.DictWriter(self._fh, fieldnames=columns, extrasaction="ignore")
        self._w.writeheader()
        self._fh.flush()

    def write(self, row: dict) -> None:
        self._w.writerow({k: (f"{v:.12g}" if isinstance(v, float) else v) for k, v in row.items()})
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


class VTKSeries:
    """ParaView series ``fields.pvd`` + ``fields_step*.vtu`` of V, p̃, H on the deformed surface (curved cells)."""

    def __init__(self, mesh, fields: dict, folder: Path, subdivision: int = 1):
        folder.mkdir(parents=True, exist_ok=True)
        self.vtk = ngs.VTKOutput(mesh, coefs=list(fields.values()), names=list(fields.keys()),
                                 filename=str(folder / "fields"), subdivision=subdivision)
        self.frames = 0

    def write(self, t: float) -> None:
        self.vtk.Do(time=t, vb=ngs.BND)
        self.frames += 1


def plot_energy(csv_path: Path, png_path: Path, title: str = "") -> None:
    """``energy.png``: log–log U_H(t) (paper Fig. results) and E_total(t)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = list(csv.DictReader(open(csv_path)))
    if len(rows) < 2:
        return
    t = np.array([float(r["t"]) for r in rows])
    keep = t > 0
    fig, ax = plt.subplots(figsize=(6, 4.2), dpi=120)
    for key, style in (("U_H", "-"), ("E_total", "--")):
        y = np.array([float(r[key]) for r in rows])
        ok = keep & (y > 0)
        ax.loglog(t[ok], y[ok], style, label={"U_H": r"$U_H=\int\frac{\kappa}{2}H^2$",
                                               "E_total": r"$\mathfrak{E}$ (total)"}[key])
    ax.set_xlabel("t")
    ax.set_ylabel("energy")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    fig.tight_layout()
    tmp = png_path.with_name(f".{png_path.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, png_path)
