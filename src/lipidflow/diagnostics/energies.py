"""Per-step diagnostics (docs/numerics.md §8): energies, dissipation, invariants, mesh quality, speed."""
from __future__ import annotations

import numpy as np
import ngsolve as ngs

from ..discretization.quadrature import DIAGNOSTIC
from ..discretization.state import State
from ..geometry.surfaces import Surface, reduced_volume
from ..models.base import Fields, Model

__all__ = ["DIAGNOSTIC_COLUMNS", "diagnostic_columns", "field_columns", "evaluate", "mesh_quality", "max_norm",
           "field_range"]

DIAGNOSTIC_COLUMNS = ["U_H", "E_pot", "E_kin", "E_total", "dissipation", "area", "volume", "reduced_volume",
                      "volume_drift", "pressure_jump", "pressure_power",
                      "min_angle_deg", "max_speed", "inverted_elements"]


def field_columns(state: State) -> list[str]:
    """``<name>_min``, ``<name>_mean``, ``<name>_max`` of every extra field (β)."""
    return [f"{name}_{stat}" for name in state.fields for stat in ("min", "mean", "max")]


#: the domain columns of the field that declares Lo/Ld domains (β of BE and LH; docs/lold.md §5): Lo area fraction,
#: contour length of the level set, Lo and Ld domain counts
DOMAIN_COLUMNS = ("lo_fraction", "contour_length", "lo_domains", "ld_domains")


def diagnostic_columns(model: Model, surface: Surface, state: State, domains: dict[str, float] | None = None
                       ) -> list[str]:
    """Keys of ``evaluate(model, surface, state, domains)``: the common ones, the energy split by term (if more
    than one), the statistics of the extra fields and, with ``domains`` ({field name: Lo/Ld level}, at most one
    field: the columns carry no field name), the domain columns."""
    parts = list(model.energy_densities(Fields.on(surface, state.V, state.H, state.fields, state.K)))
    cols = list(DIAGNOSTIC_COLUMNS)
    if len(parts) > 1:
        cols += [f"E_{k}" for k in parts]
    cols += field_columns(state)
    if domains:
        if len(domains) > 1:
            raise ValueError(f"domain diagnostics for one field only (energy.csv's columns {DOMAIN_COLUMNS} carry no "
                             f"field name): got {sorted(domains)}")
        cols += list(DOMAIN_COLUMNS)
    return cols


# element points used for max-norms: corners, edge midpoints, centroid (fields are P2: never read DOFs)
_PTS = [(0, 0), (1, 0), (0, 1), (0.5, 0), (0.5, 0.5), (0, 0.5), (1 / 3, 1 / 3)]


def max_norm(surface, cf) -> float:
    """max over corners, edge midpoints and centroids of ‖cf‖ (a scalar or vector CoefficientFunction)."""
    ir = ngs.IntegrationRule(_PTS, [0.0] * len(_PTS))
    pts = surface.mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND)
    vals = np.asarray(cf(pts)).reshape(len(pts), -1)
    return float(np.max(np.linalg.norm(vals, axis=1)))


def field_range(surface, cf) -> tuple[float, float]:
    """(min, max) of a scalar field over corners, edge midpoints and centroids."""
    ir = ngs.IntegrationRule(_PTS, [0.0] * len(_PTS))
    vals = np.asarray(cf(surface.mesh.MapToAllElements({ngs.ET.TRIG: ir}, ngs.BND))).ravel()
    return float(vals.min()), float(vals.max())


def mesh_quality(surface, corners=None) -> tuple[float, int]:
    """(smallest interior angle in degrees of the corner triangles, number of inverted elements).

    An element counts as inverted when its corner-triangle normal opposes the mean normal at its corners
    (the averaged normals of the neighbouring elements): it has folded over.
    """
    P = surface.vertex_positions() if corners is None else corners
    e1, e2, e3 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]

    def ang(u, v):
        c = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1) + 1e-300)
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))

    angles = np.stack([ang(e1, -e3), ang(e2, -e1), ang(e3, -e2)], axis=1)
    nflat = np.cross(e1, -e3)
    vidx = _vertex_index(surface)
    vn = np.zeros((surface.mesh.nv, 3))
    for k in range(3):
        np.add.at(vn, vidx[:, k], nflat)
    avg = vn[vidx].sum(axis=1)
    inverted = int(np.sum(np.einsum("ij,ij->i", nflat, avg) <= 0))
    return float(angles.min()), inverted


def _vertex_index(surface):
    cache = surface.meta.setdefault("_vertex_index", None)
    if cache is None:
        cache = np.array([[v.nr for v in el.vertices] for el in surface.mesh.Elements(ngs.BND)], dtype=int)
        surface.meta["_vertex_index"] = cache
    return cache


def evaluate(model: Model, surface: Surface, state: State, domains: dict[str, float] | None = None
             ) -> dict[str, float]:
    """Diagnostics on the current surface Γ_h^n with the FE fields (V^n, H^n) (docs/numerics.md §8).

    U_H = ∫ κ/2 H² (the paper's plotted quantity; κ = 2L for BE); E_pot = Σ of the model's energy
    densities (with the distributional K_h); E_kin = ∫ ρ/2 ‖V‖²; dissipation = D^n of the last step (computed
    on Γ_h^{n-1}); reduced volume v = V/((4π/3)R_A³), volume_drift = V/V* − 1 (V* the constraint's target, or V⁰
    when the volume is free), pressure_jump Δp and its work rate Δp (V^{n+1} − Vⁿ)/τ of the last step (§17); min/mean/max
    of every extra field; with ``domains`` ({field name: level}), that field's Lo/Ld domain statistics.
    """
    s, m = surface, model
    f = Fields.on(surface, state.V, state.H, state.fields, state.K)
    integ = lambda cf: float(s.integrate(cf, DIAGNOSTIC))  # noqa: E731
    U_H = integ(0.5 * m.helfrich_kappa * state.H ** 2)
    parts = {k: integ(v) for k, v in m.energy_densities(f).items()}
    E_pot = sum(parts.values())
    E_kin = integ(0.5 * m.rho * ngs.InnerProduct(state.V, state.V))
    min_angle, inverted = mesh_quality(s)
    area, volume = s.area(DIAGNOSTIC), s.volume(DIAGNOSTIC)
    out = {
        "U_H": U_H,
        "E_pot": E_pot,
        "E_kin": E_kin,
        "E_total": E_pot + E_kin,
        "dissipation": float(state.dissipation),
        "area": area,
        "volume": volume,
        "reduced_volume": reduced_volume(area, volume),
        "volume_drift": volume / state.volume_target - 1.0 if state.volume_target else 0.0,
        "pressure_jump": float(state.pressure_jump),
        "pressure_power": float(state.pressure_power),
        "min_angle_deg": min_angle,
        "max_speed": max_norm(s, state.V),
        "inverted_elements": inverted,
    }
    out.update({f"E_{k}": v for k, v in parts.items() if len(parts) > 1})
    for name, gf in state.fields.items():
        lo, hi = field_range(s, gf)
        out.update({f"{name}_min": lo, f"{name}_mean": integ(gf) / out["area"], f"{name}_max": hi})
    for name, level in (domains or {}).items():
        from .domains import domain_stats

        ds = domain_stats(s, state.fields[name], level)
        out.update(lo_fraction=ds["area_fraction"], contour_length=ds["contour_length"],
                   lo_domains=float(ds["n_domains"]), ld_domains=float(ds["n_domains_below"]))
    return out
