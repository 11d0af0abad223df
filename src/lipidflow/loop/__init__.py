"""The run loop: clock, schedules, callbacks and writers (the writers live in :mod:`lipidflow.io.writers`)."""
from .adaptive import AdaptiveDt
from .callbacks import Callback, FunctionCallback, HalveDt, MinAngle, RunFailed, default_checks
from .schedules import IterationInterval, Schedule, TimeInterval, WallTimeInterval
from .simulation import Clock, Simulation
from .startup import GradedStart

__all__ = ["AdaptiveDt", "Callback", "FunctionCallback", "HalveDt", "MinAngle", "RunFailed", "default_checks",
           "IterationInterval", "Schedule", "TimeInterval", "WallTimeInterval", "Clock", "Simulation", "GradedStart"]
