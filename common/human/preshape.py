"""The hand as a person reaches for a pinch: open, with the thumb already turned to oppose.

People turn the thumb into opposition during the reach, not at contact (reach-to-grasp): a
closure that starts from the flat hand sweeps the thumb across the palm, toward the
fingers' side of the object, instead of bringing it onto the opposite face. The in-process
grasp trials (``common.sim.grasp_trials``) and the loop's simulated operator
(``common.sim.operator_tasks``) both start their pinches from this pose.
"""

from __future__ import annotations

import numpy as np

from common.human.hand import HandModel

__all__ = ["open_thumb_opposed"]


def open_thumb_opposed(hand: HandModel, q_grasp_rad: np.ndarray) -> np.ndarray:
    """The open hand (``q20`` [rad]) with the thumb's opposition DoF (CMC abduction, the
    first of ``q20``) as in the grasp ``q_grasp_rad`` it is reaching for."""
    q = hand.pose("open")
    q[0] = float(np.asarray(q_grasp_rad, float)[0])
    return q
