"""Shared fixtures: small surfaces and a stepper factory."""
import pytest

from lipidflow.geometry.surfaces import Perturbation, sphere
from lipidflow.models.nsh import NSHParams, SurfaceNavierStokesHelfrich
from lipidflow.timestepping.ale import ALEStepper
from lipidflow.timestepping.bdf2 import BDF2Stepper

STEPPERS = {"euler": ALEStepper, "bdf2": BDF2Stepper}

PAPER_PERTURBATION = [Perturbation(5, 3, 0.5)]


@pytest.fixture
def make_stepper():
    """make_stepper(surface, dt, scheme="euler", **nsh_params) -> initialised stepper for the NSH model."""

    def make(surface, dt, velocity=(0, 0, 0), angular_velocity=(0, 0, 0), scheme="euler", **params):
        st = STEPPERS[scheme](SurfaceNavierStokesHelfrich(NSHParams(**params)), surface, dt)
        st.initialize(velocity, angular_velocity)
        return st

    return make


@pytest.fixture
def perturbed_sphere():
    def make(maxh=0.3):
        return sphere(1.0, maxh, PAPER_PERTURBATION)

    return make
