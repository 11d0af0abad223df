"""Time schemes as data (docs/numerics.md §15): a registry of multistep (BDF) formulas, each with its coefficients,
order, start-up and error constant. The one stepper (:class:`~lipidflow.timestepping.ale.ALEStepper`) reads them;
adding a scheme is a subclass of :class:`Scheme` and its :func:`register_scheme` call.

A k-step scheme advances with steps τ_n = t^{n+1} − t^n and

* the difference quotient ∂_τu^{n+1} = (α₀u^{n+1} + α₁u^n + … + α_k u^{n+1−k})/τ_n (:meth:`Scheme.alphas`);
* the extrapolation ũ = Σ_j e_j u^{n−j} of u to t^{n+1} that linearises the step (:meth:`Scheme.extrapolation`):
  the surface Γ̃ the step is assembled on, the mesh-relative velocity w̃, H̃ and the fields' φ̃;
* the factor C_c/(C_c + C_p) of Milne's device (:meth:`Scheme.milne_factor`): the local error of the step is
  that factor times the difference of u^{n+1} and the extrapolation of degree ``order`` through u^n, …

With fewer levels than the scheme needs (the first steps after the start or a reparametrisation) the formulas of
the lower-order member of the family are used: BDF2 starts with one BDF1 step.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

from .registry import Registry

__all__ = ["Scheme", "BDF1", "BDF2", "register_scheme", "get_scheme", "scheme_names"]


class Scheme(ABC):
    """A linear multistep scheme for the whole coupled step. ``taus`` = [τ_n, τ_{n−1}, …] (the current step first),
    as many as the history holds (at most ``steps``)."""

    name: str = ""
    order: int = 1     #: order of consistency (the controller's exponent is 1/(order + 1))
    steps: int = 1     #: levels u^n, …, u^{n+1−steps} the formulas need
    startup_levels: int = 0   #: fixed-τ runs: halvings of the first step (graded start, loop/startup.py)

    @abstractmethod
    def alphas(self, taus: list[float]) -> tuple[float, ...]:
        """(α₀, …, α_j) of ∂_τ for the levels available (j = len(taus)); Σα = 0 and Σα_i(t^{n+1−i} − t^{n+1}) = τ_n."""

    @abstractmethod
    def extrapolation(self, taus: list[float]) -> tuple[float, ...]:
        """(e₀, …, e_{j−1}): ũ = Σ e_i u^{n−i}, Σ e = 1."""

    @abstractmethod
    def milne_factor(self, taus: list[float]) -> float:
        """C_c/(C_c + C_p) of the step, ``taus`` holding ``order`` + 1 steps: [τ_n, τ_{n−1}, …]."""


class BDF1(Scheme):
    """Backward Euler (the paper's scheme): ∂_τu = (u^{n+1} − u^n)/τ, linearised about u^n (Γ̃ = Γ^n)."""

    name, order, steps = "euler", 1, 1

    def alphas(self, taus):
        return (1.0, -1.0)

    def extrapolation(self, taus):
        return (1.0,)

    def milne_factor(self, taus):
        tau, tau1 = taus[:2]
        return tau / (2 * tau + tau1)     # C_c = −1/2 (per τ²u''), C_p = (τ + τ₁)/(2τ) of the linear extrapolation


class BDF2(Scheme):
    """Variable-step BDF2, ω = τ_n/τ_{n−1}: α₀ = (1 + 2ω)/(1 + ω), α₁ = −(1 + ω), α₂ = ω²/(1 + ω); linearised about the
    linear extrapolation ũ = (1 + ω)u^n − ωu^{n−1}; zero-stable for ω < 1 + √2 (the controllers limit growth to 2)."""

    name, order, steps = "bdf2", 2, 2
    startup_levels = 4

    def alphas(self, taus):
        if len(taus) < 2:
            return BDF1.alphas(self, taus)
        omega = taus[0] / taus[1]
        return (1 + 2 * omega) / (1 + omega), -(1 + omega), omega**2 / (1 + omega)

    def extrapolation(self, taus):
        if len(taus) < 2:
            return (1.0,)
        omega = taus[0] / taus[1]
        return (1 + omega, -omega)

    def milne_factor(self, taus):
        tau, tau1, tau2 = taus[:3]
        a0 = self.alphas(taus[:2])[0]
        return tau / (tau + a0 * (tau + tau1 + tau2))


_REGISTRY = Registry("time.scheme")


def register_scheme(cls: type[Scheme]) -> type[Scheme]:
    """Register a :class:`Scheme` subclass under its ``name`` (``time.scheme`` in the config)."""
    return _REGISTRY.register(cls)


def get_scheme(name: str) -> Scheme:
    """An instance of the registered scheme ``name``; KeyError naming the registered ones."""
    return _REGISTRY.get(name)


def scheme_names() -> list[str]:
    return _REGISTRY.names()


register_scheme(BDF1)
register_scheme(BDF2)
