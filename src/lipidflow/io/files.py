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
    """A CSV log (``energy.csv``, ``timings.csv``): one row per logged step, flushed at once.

    ``resume_after=n`` keeps the existing rows with step ≤ n (rewritten atomically: a partial last line
    from a kill is dropped) and appends after them.
    """

    def __init__(self, path: Path, columns: list[str], resume_after: int | None = None):
        self.path, self.columns = Path(path), columns
        keep: list[dict] = []
        if resume_after is not None and self.path.is_file():
            with open(self.path, newline="") as fh:
                keep = [r for r in csv.DictReader(fh) if r.get("step", "").isdigit() and int(r["step"]) <= resume_after]
        import io

        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in keep:
            w.writerow(r)
        atomic_write_text(self.path, buf.getvalue())
        self._fh = open(self.path, "a", newline="")
        self._w = csv.DictWriter(self._fh, fieldnames=columns, extrasaction="ignore", lineterminator="\n")

    def write(self, row: dict) -> None:
        self._w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


class VTKSeries:
    """ParaView series ``fields.pvd`` + ``fields_<step>.vtu`` of V, p̃, H (β, K_h) on the deformed surface.

    Each frame is written under a temporary name and renamed; the .pvd index is rewritten atomically, so a
    kill never leaves a broken series, and a resumed run continues it.
    """

    def __init__(self, mesh, fields: dict, folder: Path, subdivision: int = 1, frames=None):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.mesh, self.fields, self.subdivision = mesh, fields, subdivision
        self.frames: list[tuple[float, str]] = [tuple(f) for f in (frames or [])]
        keep = {name for _, name in self.frames}
        for f in self.folder.glob("fields_*.vtu"):  # frames past the checkpoint of a resumed run
            if f.name not in keep:
                f.unlink()

    def write(self, t: float, step: int) -> None:
        name = f"fields_{step:07d}"
        tmp = self.folder / f".tmp_{name}"
        ngs.VTKOutput(self.mesh, coefs=list(self.fields.values()), names=list(self.fields.keys()),
                      filename=str(tmp), subdivision=self.subdivision).Do(vb=ngs.BND)
        os.replace(self.folder / f".tmp_{name}.vtu", self.folder / f"{name}.vtu")
        self.frames.append((t, f"{name}.vtu"))
        body = "".join(f'<DataSet timestep="{tt!r}" file="{fn}"/>\n' for tt, fn in self.frames)
        atomic_write_text(self.folder / "fields.pvd", '<?xml version="1.0"?>\n<VTKFile type="Collection" '
                          f'version="0.1">\n<Collection>\n{body}</Collection>\n</VTKFile>\n')


def plot_energy(csv_path: Path, png_path: Path, title: str = "") -> None:
    """``energy.png``: log–log U_H(t) (paper Fig. results) and E_total(t)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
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
