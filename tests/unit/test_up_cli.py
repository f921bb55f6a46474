"""``teleop up``'s command line: what each option hands to which service (no processes)."""

import pytest

from services.up import STACK_SERVICES, build_extra, parser


def _sets(args: list[str]) -> list[str]:
    """The ``--set`` values in a service's argument list."""
    return [args[i + 1] for i, a in enumerate(args) if a == "--set"]


def test_task_rate_and_priority_reach_the_right_services():
    extra = build_extra(parser().parse_args(
        ["--task", "grasp_bottle", "--rate", "250", "--realtime-priority", "10",
         "--set", "capture.device.hold_s=600"]))
    assert set(extra) == set(STACK_SERVICES)
    for service in STACK_SERVICES:
        assert "realtime_priority=10" in _sets(extra[service]), service
    driver = _sets(extra["robot_driver"])
    assert "auto_arm=true" in driver and 'objects=["bottle"]' in driver
    capture = _sets(extra["capture"])
    assert {'device.task="grasp_bottle"', "glove_rate_hz=250.0", "imu_rate_hz=250.0",
            "device.hold_s=600"} <= set(capture)
    assert capture[-1] == "device.hold_s=600"  # the user's --set comes last: it wins


def test_normal_scheduler_by_default():
    extra = build_extra(parser().parse_args([]))
    assert not any("realtime_priority" in s for a in extra.values() for s in _sets(a))


@pytest.mark.parametrize("value", ["100", "-1", "ten"])
def test_realtime_priority_outside_0_99_fails_at_the_command_line(value, capsys):
    with pytest.raises(SystemExit) as exc:
        parser().parse_args(["--realtime-priority", value])
    assert exc.value.code == 2
    assert "SCHED_FIFO priority 1-99" in capsys.readouterr().err


def test_set_without_a_service_name_is_refused():
    with pytest.raises(SystemExit, match="SERVICE.PATH=VALUE"):
        build_extra(parser().parse_args(["--set", "glove_rate_hz=5"]))
