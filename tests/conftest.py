"""Shared fixtures: small surfaces and a stepper factory."""
import pytest

from lipidflow.geometry.surfaces import Perturbation, sphere
from lipidflow.models.nsh import NSHParams, SurfaceNavierStokesHelfrich
from functools import partial

from lipidflow.timestepping.ale import ALEStepper
from lipidflow.timestepping.schemes import scheme_names

#: the mesh motion the tests use with each scheme
MOTION = {"euler": "bgn", "bdf2": "area"}
#: scheme name -> stepper class (model, surface, dt, **kw) with that scheme and its test motion
STEPPERS = {name: partial(ALEStepper, scheme=name, motion=MOTION.get(name, "bgn")) for name in scheme_names()}

PAPER_PERTURBATION = [Perturbation(5, 3, 0.5)]


@pytest.fixture
def make_stepper():
    """make_stepper(surface, dt, scheme="euler", motion="bgn", **nsh_params) -> initialised stepper for the NSH model."""

    def make(surface, dt, velocity=(0, 0, 0), angular_velocity=(0, 0, 0), scheme="euler", motion=None, **params):
        st = ALEStepper(SurfaceNavierStokesHelfrich(NSHParams(**params)), surface, dt, scheme=scheme,
                        motion=motion or MOTION[scheme])
        st.initialize(velocity, angular_velocity)
        return st

    return make


@pytest.fixture
def perturbed_sphere():
    def make(maxh=0.3):
        return sphere(1.0, maxh, PAPER_PERTURBATION)

    return make
