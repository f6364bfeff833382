"""A failing marker build never stops the control loop: skipped, logged and counted."""

from closed_loop.harness import ClosedLoop


def test_marker_failure_is_counted_and_control_goes_on(ros_context, executor):
    loop = ClosedLoop(ros_context, executor, controller_params={"markers": {"rate": 50.0}})

    def broken(kin, states):
        raise ValueError("no markers today")

    loop.controller.markers.markers.build = broken
    assert loop.run_for(0.5)
    ctl = loop.controller
    assert ctl.faults.counts["visualization"] >= 20  # 50 Hz over 0.5 s
    assert ctl.qp_failures == 0
    assert "no markers today" in ctl.last_error
    assert loop.sim.missed_deadlines == 0  # lockstep: every state was answered in time
    assert ctl.cycles >= 100
