from looming.control.failsafe import FailSafe, Health
from looming.types import Command, ControlOutput, Velocity

FORWARD = ControlOutput(Command.FORWARD, Velocity(1.0, 0, 0, 0))


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_fresh_frame_passes_the_command_through():
    clk = Clock()
    fs = FailSafe(0.3, 2.0, clock=clk)
    fs.frame_arrived()
    out = fs.output(FORWARD)
    assert out.health is Health.OK and out.control is FORWARD


def test_stale_frame_hovers_at_once_then_lands():
    clk = Clock()
    fs = FailSafe(0.3, 2.0, clock=clk)
    fs.frame_arrived()
    clk.t = 0.31
    out = fs.output(FORWARD)
    assert out.health is Health.STALE and out.control.velocity.is_zero
    assert out.control.command is Command.HOVER
    clk.t = 2.2
    assert fs.output(FORWARD).control.command is Command.HOVER
    clk.t = 2.32
    out = fs.output(FORWARD)
    assert out.control.command is Command.LAND and out.health is Health.LANDING
    # once landing, a fresh frame does not bring a forward command back
    fs.frame_arrived()
    assert fs.output(FORWARD).control.command is Command.LAND


def test_no_frame_yet_never_flies_forward():
    fs = FailSafe(0.3, 2.0, clock=Clock())
    assert fs.output(FORWARD).control.command is Command.HOVER


def test_pipeline_error_and_lost_link_hover():
    clk = Clock()
    fs = FailSafe(0.3, 2.0, clock=clk)
    fs.frame_arrived()
    fs.perception(False)
    assert fs.output(FORWARD).health is Health.PERCEPTION_ERROR
    fs.perception(True)
    assert fs.output(FORWARD).health is Health.OK
    fs.link(False)
    out = fs.output(FORWARD)
    assert out.health is Health.LINK_LOST and out.control.velocity.is_zero


def test_recovery_before_land_after_resets_the_fault_timer():
    clk = Clock()
    fs = FailSafe(0.3, 1.0, clock=clk)
    fs.frame_arrived()
    clk.t = 0.9
    assert fs.output(FORWARD).control.command is Command.HOVER
    fs.frame_arrived()
    assert fs.output(FORWARD).control is FORWARD
    clk.t = 1.5  # stale again: a new fault, the timer starts again
    assert fs.output(FORWARD).control.command is Command.HOVER


def test_explicit_land_is_sticky():
    fs = FailSafe(0.3, 1.0, clock=Clock())
    fs.frame_arrived()
    fs.land("end of source")
    out = fs.output(FORWARD)
    assert out.control.command is Command.LAND and out.reason == "end of source"
