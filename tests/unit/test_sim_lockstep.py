"""The whole loop in one process and simulated time (``common.sim.lockstep``)."""

from __future__ import annotations

import pytest

from common.sim.lockstep import run_task
from common.sim.tasks import HOLD_S, LIFT_HEIGHT_M

pytestmark = pytest.mark.slow


def test_simulated_operator_lifts_the_bottle_in_lockstep():
    """The paper's criterion, met by the operator through mappers, guard and MuJoCo."""
    r = run_task("grasp_bottle", duration_s=60.0)
    assert r.success, r
    assert r.lift_height_m >= LIFT_HEIGHT_M and r.hold_s >= HOLD_S
    assert r.operator_result["failed_step"] is None
    # the fingers closed by feel: contact came before the full grasp pose
    assert 0.0 < r.operator_result["contact_closure"] < 1.0


def test_simulated_operator_stacks_the_red_block_on_the_green_one_in_lockstep():
    """Pinched from above and set down on the green block (from the side, the palm centre had
    to go 1.6 cm above the table beside the block and the first reach timed out)."""
    r = run_task("stack_blocks", duration_s=60.0)
    assert r.operator_result["failed_step"] is None, r
    assert r.success, r
