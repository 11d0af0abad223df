"""Models: each one file declaring its stresses and energies; importing registers them."""
from .base import MODELS, Fields, Model, Stress, register_model
from .nsh import NSHParams, SurfaceNavierStokesHelfrich

__all__ = ["MODELS", "Fields", "Model", "Stress", "register_model", "NSHParams", "SurfaceNavierStokesHelfrich"]
