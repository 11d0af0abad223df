"""AdaptiveDt (docs/numerics.md §15.3) on a stand-in stepper whose estimate is err(τ) = C τ³ + floor: the
controller rejects while the estimate falls like τ³, and accepts a retry whose estimate stalls (a part that does
not shrink with τ, as the area feedback puts into V) instead of driving τ to dt_min."""
from types import SimpleNamespace

import pytest

from lipidflow.loop.adaptive import AdaptiveDt


class FakeStepper:
    def __init__(self, dt, C, floor):
        self.dt, self.C, self.floor = dt, C, floor
        self.local_error = None
        self.loads = 0

    def step(self):
        self.local_error = self.C * self.dt**3 + self.floor

    def set_dt(self, dt):
        self.dt = dt

    def load_state(self, snapshot):
        self.loads += 1


def _advance(ctrl, stepper, t_end=1.0):
    """One accepted step (with its retries); returns the accepted τ."""
    sim = SimpleNamespace(stepper=stepper, clock=SimpleNamespace(t=0.0, step=0), t_end=t_end)
    for _ in range(200):
        tau = stepper.dt
        stepper.step()
        if ctrl.judge(sim, None):
            return tau
    raise AssertionError("no step accepted in 200 attempts")


def test_rejects_while_the_estimate_falls_with_the_order():
    tol = 1e-4
    st = FakeStepper(dt=0.1, C=1.0, floor=0.0)              # err(0.1) = 1e-3 > tol
    ctrl = AdaptiveDt(tol, dt_min=1e-7, dt_max=1.0, order=2)
    tau = _advance(ctrl, st)
    assert st.C * tau**3 <= tol
    assert ctrl.rejected >= 1 and ctrl.stalled_accepts == 0 and ctrl.dt_min_accepts == 0


def test_accepts_a_retry_whose_estimate_stalls_instead_of_collapsing_tau():
    tol = 1e-4
    st = FakeStepper(dt=0.1, C=1.0, floor=1.2e-4)           # no τ brings err below tol
    logs = []
    ctrl = AdaptiveDt(tol, dt_min=1e-7, dt_max=1.0, order=2, log=logs.append)
    tau = _advance(ctrl, st)
    assert tau > 1e-2, tau                                    # not dt_min: a few rejections, then accepted
    assert ctrl.stalled_accepts == 1 and ctrl.dt_min_accepts == 0
    assert ctrl.rejected <= 3 and st.loads == ctrl.rejected
    assert "accepted" in logs[-1]
    # the next step starts from a fresh attempt history: a clean estimate is judged normally again
    st.floor = 0.0
    st.dt = 0.1
    _advance(ctrl, st)
    assert ctrl.stalled_accepts == 1
    assert ctrl.summary_items() == {"rejected_steps": ctrl.rejected, "dt_min_accepts": 0, "stalled_accepts": 1}


@pytest.mark.parametrize("floor", [0.0, 1.2e-4])
def test_checkpoint_meta_round_trip(floor):
    st = FakeStepper(dt=0.1, C=1.0, floor=floor)
    ctrl = AdaptiveDt(1e-4, dt_min=1e-7, dt_max=1.0, order=2)
    _advance(ctrl, st)
    other = AdaptiveDt(1e-4, dt_min=1e-7, dt_max=1.0, order=2)
    other.restore(ctrl.checkpoint_meta())
    assert other.summary_items() == ctrl.summary_items()


def test_a_retry_never_goes_below_dt_min():
    """τ just above dt_min, estimate far above tol and falling with τ: the retry is at dt_min, not safety·τ
    below it (which the controller would then accept as a step 'at dt_min')."""
    tol, dt_min = 1e-4, 1e-3
    st = FakeStepper(dt=1.05e-3, C=1e9, floor=0.0)           # err(1e-3) = 1 >> tol
    ctrl = AdaptiveDt(tol, dt_min=dt_min, dt_max=1.0, order=2)
    tau = _advance(ctrl, st)
    assert tau == pytest.approx(dt_min, rel=1e-12)
    assert ctrl.rejected == 1 and ctrl.dt_min_accepts == 1
