"""Plots of a run: ``energy.png`` (log–log U_H(t) as in the paper's Fig. results, and E_total)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from .csvlog import read_csv_columns
from .files import atomic_path

__all__ = ["plot_energy", "save_figure", "agg"]


class _AggPlots:
    """The few pyplot calls the package draws with, on Agg canvases outside pyplot: no display is needed and the
    backend of the user's session (a notebook, an interactive plt.show()) is left alone."""

    @staticmethod
    def figure(**kwargs):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(**kwargs)
        FigureCanvasAgg(fig)
        return fig

    @classmethod
    def subplots(cls, *args, figsize=None, dpi=None, **kwargs):
        fig = cls.figure(figsize=figsize, dpi=dpi)
        return fig, fig.subplots(*args, **kwargs)

    @staticmethod
    def rc_context(rc):
        import matplotlib

        return matplotlib.rc_context(rc)

    @staticmethod
    def close(fig=None) -> None:
        """Nothing to do: the figure is not registered with pyplot."""


def agg():
    """Figure factories on the Agg canvas (``figure``, ``subplots``, ``rc_context``, ``close``, as in pyplot),
    without switching pyplot's backend."""
    return _AggPlots


def save_figure(fig, paths: Sequence[Path]) -> None:
    """Write the figure to each path atomically (format from the suffix)."""
    for p in paths:
        p = Path(p)
        with atomic_path(p) as tmp:
            fig.savefig(tmp, format=p.suffix.lstrip("."))


def plot_energy(csv_path: Path, png_path: Path, title: str = "") -> None:
    """``energy.png``: log–log U_H(t) (paper Fig. results) and E_total(t)."""
    plt = agg()
    col = read_csv_columns(csv_path, ("t", "U_H", "E_total"))
    if len(col.get("t", ())) < 2:
        return
    t = col["t"]
    keep = t > 0
    fig, ax = plt.subplots(figsize=(6, 4.2), dpi=120)
    labels = {"U_H": r"$U_H=\int\frac{\kappa}{2}H^2$", "E_total": r"$\mathfrak{E}$ (total)"}
    for key, style in (("U_H", "-"), ("E_total", "--")):
        y = col[key]
        ok = keep & (y > 0)
        ax.loglog(t[ok], y[ok], style, label=labels[key])
    ax.set_xlabel("t")
    ax.set_ylabel("energy")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    fig.tight_layout()
    save_figure(fig, [png_path])
    plt.close(fig)
