"""Pieces of the config schema that the geometry's own tables share with :mod:`lipidflow.config` (which imports
:mod:`lipidflow.geometry.initial_fields`, so they cannot live in config)."""
from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, model_validator

__all__ = ["_Strict", "HarmonicTerm", "closed_range"]


class _Strict(BaseModel):
    """Unknown keys rejected, no coercion, immutable, no inf/nan."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)  # the field docstrings are the config reference's docs


def closed_range(lo: int, hi: int):
    """A validator of lo ≤ v ≤ hi with the message "must be in [lo, hi]"."""
    def check(v):
        if not lo <= v <= hi:
            raise ValueError(f"must be in [{lo}, {hi}]")
        return v
    check.bounds = f"[{lo}, {hi}]"  # read by the config reference (docs/_ext)
    return AfterValidator(check)


class HarmonicTerm(_Strict):
    """One term A_lm Y_lm(x̂) of a real orthonormal harmonic expansion: ``[surface] perturbation`` (of the radius)
    and ``[initial.<field>] perturbation`` (of a field's initial value)."""

    l: Annotated[int, closed_range(0, 60)]
    """Degree l of Y_lm."""
    m: int
    """Order m of Y_lm, |m| ≤ l (m < 0: the sine harmonics)."""
    amplitude: float
    """Coefficient A_lm."""

    @model_validator(mode="after")
    def _m_range(self):
        if abs(self.m) > self.l:
            raise ValueError(f"|m| must be <= l (got l={self.l}, m={self.m})")
        return self
