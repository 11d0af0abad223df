"""Models: each one file declaring its stresses and energies; importing registers them."""
from .base import MODELS, Fields, Model, OrderParameterModel, Stress, register_model
from .beris_edwards import BEParams, SurfaceBerisEdwards
from .landau_helfrich import HydrodynamicSurfaceLandauHelfrich, LHParams
from .nsh import NSHParams, SurfaceNavierStokesHelfrich

__all__ = ["MODELS", "Fields", "Model", "Stress", "register_model", "NSHParams", "SurfaceNavierStokesHelfrich",
           "LHParams", "HydrodynamicSurfaceLandauHelfrich", "BEParams", "SurfaceBerisEdwards"]
