"""The energy.csv row: one object declares the columns and fills them (a missing or extra key is an error)."""
from __future__ import annotations

import math

from ..discretization.state import State
from ..geometry.surfaces import Surface
from ..models.base import Model
from .coexistence import domain_threshold
from .energies import diagnostic_columns, evaluate

__all__ = ["EnergyRecord", "RowMismatch", "EnergyLedger"]


class RowMismatch(KeyError):
    """A row whose keys are not the declared columns (a programming error, never silently dropped)."""


class EnergyLedger:
    """E^n of the last accepted step, the older levels E^{n−1}, … the scheme's difference quotient needs, and the
    largest step increase of the total energy (the energy law)."""

    def __init__(self, E_prev: float = math.nan, max_increase: float = 0.0, older=()):
        self.E_prev, self.max_increase = E_prev, max_increase
        self.older = [float(x) for x in older]   # [E^{n−1}, …] of the accepted steps

    def residual(self, E: float, dt: float, dissipation: float, power: float = 0.0, alphas=(1.0, -1.0)) -> float:
        """r = ∂_τE^{n+1} + D^{n+1} − P^{n+1} (docs/numerics.md §8, §17), ∂_τE = (α₀E^{n+1} + α₁E^n + …)/τ with the
        step's coefficients ``alphas`` (Euler: (E^{n+1} − E^n)/τ): the residual of the energy law dE/dt = −D + P,
        O(τ^k) + the space error; P = Δp (V^{n+1} − Vⁿ)/τ is the work rate of the volume constraint."""
        levels = [self.E_prev, *self.older]
        dE = alphas[0] * E + sum(a * e for a, e in zip(alphas[1:], levels))
        return dE / dt + dissipation - power

    def shift(self, jump: float) -> None:
        """Every level moves by ``jump`` (a remesh's energy jump: the law holds between remeshes)."""
        self.E_prev += jump
        self.older = [e + jump for e in self.older]

    def accept(self, E: float) -> None:
        self.max_increase = max(self.max_increase, E - self.E_prev)
        self.older = [self.E_prev, *self.older][:2]
        self.E_prev = E


class EnergyRecord:
    """Columns and values of one energy.csv row: step, t, τ, the diagnostics of
    :func:`~lipidflow.diagnostics.energies.evaluate`, the energy residual and the area drift A/A₀ − 1."""

    def __init__(self, model: Model, surface: Surface, state: State, extra_columns=()):
        self.model, self.surface, self.state = model, surface, state
        # the Lo/Ld level of the domain columns of the field that declares them: fixed by the parameters and the
        # initial area (docs/lold.md §5)
        self.domain_levels = {f.name: domain_threshold(f, surface.area()) for f in model.fields()
                              if f.domains is not None}
        self.columns = ["step", "t", "dt", *diagnostic_columns(model, surface, state, self.domain_levels),
                        "energy_residual", "area_drift", *extra_columns]

    def evaluate(self) -> dict:
        return evaluate(self.model, self.surface, self.state, self.domain_levels)

    def row(self, step: int, t: float, dt: float, diag: dict, residual: float, area_drift: float,
            extra: dict | None = None) -> dict:
        row = {"step": step, "t": t, "dt": dt, **diag, "energy_residual": residual, "area_drift": area_drift,
               **(extra or {})}
        self.check(row)
        return row

    def check(self, row: dict) -> None:
        if list(row) != self.columns:
            missing = [c for c in self.columns if c not in row]
            extra = [k for k in row if k not in self.columns]
            raise RowMismatch(f"energy row does not match its columns: missing {missing}, extra {extra}")
